// One simulated user's WebSocket connection, client role, framed by ws_client_framing.hpp: the
// socket, its read buffer, what its reader has seen, and why it is stopping. Touched only from
// its shard's thread: by the user's reader coroutine and by the pacer (which holds it by
// shared_ptr while the user is due a pose).
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim_options.hpp"

namespace embody::sim {

inline constexpr size_t kReadBuffer = 64 * 1024;  // one read takes every frame the socket holds

enum class StopReason { none, redirect, run_over, broken };

struct Link {
  explicit Link(boost::asio::io_context& ioc, size_t user_index)
      : socket(ioc), watchdog(ioc), mask_state(static_cast<uint32_t>(0x9e3779b9u ^ (user_index * 2654435761u)) | 1u) {}

  boost::asio::ip::tcp::socket socket;
  boost::asio::steady_timer watchdog;  // connect / welcome / close deadlines: cancels the socket
  bool timed_out = false;

  // Reading.
  std::vector<uint8_t> in = std::vector<uint8_t>(kReadBuffer);
  size_t in_begin = 0, in_end = 0;  // unparsed bytes are in[in_begin, in_end)
  std::vector<uint8_t> fragments;   // a fragmented message being put together (never seen in v1)
  uint8_t fragments_opcode = 0;     // 0: none open

  // What the reader has seen.
  bool welcomed = false;              // on this connection (echo mode: at once)
  bool refused = false;               // an error before welcome: this user gives up
  std::optional<WsUrl> redirect;      // the server sent one: reconnect there after the close
  bool stop_reading = false;          // a protocol error or a refusal: read no further
  bool ended = false;                 // the reader is done: the pacer drops this user

  // Writing.
  std::vector<uint8_t> frame_out;  // control and text frames are put together here (no allocation
                                   // once it has grown to the longest)
  std::string out_pending;         // bytes the socket did not take at once: flush_link writes them
  bool flushing = false;

  // Closing.
  StopReason stop = StopReason::none;
  bool close_sent = false, close_received = false;
  uint16_t close_code = 0;
  std::string close_reason;

  // xorshift32 for the frames' masking keys: a client must mask, but the keys need not be
  // unpredictable here (the server is ours and on loopback).
  uint32_t mask_state;
  uint32_t next_mask() {
    mask_state ^= mask_state << 13;
    mask_state ^= mask_state >> 17;
    mask_state ^= mask_state << 5;
    return mask_state;
  }
};

}  // namespace embody::sim
