// One chaos actor's connection: TCP, the WebSocket upgrade and messages through Beast (a client
// stream, masked frames), plus the raw ways out a well-behaved client never takes: bytes written
// past the WebSocket layer (half a request, half a frame, an unmasked frame), a TCP close with no
// close frame, a reset. Every wait is bounded: writes by a watchdog, the upgrade and the close
// handshake by the stream's own timeout.
#pragma once

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "sim_options.hpp"

namespace embody::sim::chaos {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
inline constexpr auto kTuple = net::as_tuple(net::use_awaitable);

// The bytes of one client frame (masked unless `masked` is false), for the raw writes.
std::vector<uint8_t> client_frame(uint8_t opcode, std::span<const uint8_t> payload, uint32_t key, bool masked = true);

class Link {
 public:
  explicit Link(net::any_io_executor ex);

  // TCP to url's host and port; `receive_buffer` > 0 sets SO_RCVBUF first (a small one makes a
  // reader that stops reading fill up quickly).
  net::awaitable<bool> connect(const WsUrl& url, int receive_buffer = 0);
  net::awaitable<bool> upgrade(const WsUrl& url);  // after connect
  net::awaitable<bool> send_text(std::string_view text);
  net::awaitable<bool> send_binary(std::span<const uint8_t> bytes);
  net::awaitable<bool> write_raw(std::span<const uint8_t> bytes);  // on the socket, no framing

  // The next message (false: the stream ended; see close_code() and error()).
  net::awaitable<bool> read();
  bool got_text() const { return ws_.got_text(); }
  std::span<const uint8_t> message() const;
  void consume() { buffer_.consume(buffer_.size()); }

  // Ways out. close_handshake: a close frame, then wait (bounded) for the server's reply.
  net::awaitable<void> close_handshake(uint16_t code = 1000);
  void close_fin();
  void close_rst();

  bool upgraded() const { return upgraded_; }
  uint16_t close_code() const { return close_code_; }        // 0: no close frame came
  const std::string& close_reason() const { return close_reason_; }
  const beast::error_code& error() const { return error_; }
  tcp::socket& socket() { return beast::get_lowest_layer(ws_).socket(); }

 private:
  net::awaitable<bool> guarded_write(std::span<const uint8_t> bytes, bool text);
  void arm_watchdog();

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  net::steady_timer watchdog_;
  bool upgraded_ = false;
  uint16_t close_code_ = 0;
  std::string close_reason_;
  beast::error_code error_;
};

}  // namespace embody::sim::chaos
