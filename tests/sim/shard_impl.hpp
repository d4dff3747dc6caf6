// Shard::Impl (user_session.hpp): one shard's users and pacer. Its parts, one file each:
//   user_session.cpp   a user's life: ramp, connect, upgrade, hello, read to the end, redirects
//   shard_receive.cpp  what the server sends: frames, control messages, snapshots, acks
//   shard_pacer.cpp    pose frames at each user's deadlines, bye at the end
//   shard_send.cpp     writing frames to a link, the watchdog, a broken link
#pragma once

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sim_link.hpp"
#include "sim_state.hpp"
#include <embody/protocol/snapshot_frame.hpp>
#include <embody/protocol/snapshot_scan.hpp>
#include "user_session.hpp"
#include "ws_client_framing.hpp"

namespace embody::sim {

using LinkPtr = std::shared_ptr<Link>;

struct Shard::Impl {
  Impl(SimShared& shared, boost::asio::io_context& context);

  // A welcomed user's next pose deadline; `due` is a min-heap of them.
  struct Due {
    Clock::time_point at;
    SimUser* user;
    LinkPtr link;
  };
  static bool later(const Due& a, const Due& b) { return a.at > b.at; }

  SimShared& sh;
  boost::asio::io_context& ioc;
  boost::asio::steady_timer pacer_timer;
  Clock::time_point pacer_wake = Clock::time_point::max();
  Clock::duration period;
  std::vector<Due> due;
  protocol::Snapshot scratch;  // the sampled full decodes
  // The hot counters, added to sh.counters by flush (no shared cache line per frame).
  uint64_t snapshots = 0, bytes_in = 0, poses = 0, bytes_out = 0;
  uint64_t voice_sent = 0, voice_heard = 0, voice_heard_bytes = 0;

  void flush();
  // A problem of user `u`: counted as an error and logged.
  void report_error(const SimUser& u, const std::string& what);

  // user_session.cpp
  boost::asio::awaitable<void> run_user(SimUser& u);
  boost::asio::awaitable<std::optional<WsUrl>> run_connection(SimUser& u, const WsUrl& url);
  boost::asio::awaitable<bool> open_socket(const LinkPtr& l, const SimUser& u, const WsUrl& url);
  boost::asio::awaitable<bool> upgrade(const LinkPtr& l, const SimUser& u, const WsUrl& url);
  bool say_hello(const LinkPtr& l, SimUser& u);
  void on_welcomed(const LinkPtr& l, SimUser& u);
  boost::asio::awaitable<boost::system::error_code> read_until_closed(const LinkPtr& l, SimUser& u);
  bool parse_buffered_frames(const LinkPtr& l, SimUser& u, int64_t now_ns, size_t& needed);
  std::optional<WsUrl> account_for_end(const LinkPtr& l, const SimUser& u, const boost::system::error_code& ec);
  void fail_connect(const SimUser& u, const std::string& what);

  // shard_receive.cpp
  void on_frame(const LinkPtr& l, SimUser& u, const ws::Frame& f, int64_t now_ns);
  void on_control_frame(const LinkPtr& l, SimUser& u, const ws::Frame& f);
  void on_data_frame(const LinkPtr& l, SimUser& u, const ws::Frame& f, int64_t now_ns);
  void on_message(const LinkPtr& l, SimUser& u, uint8_t opcode, std::span<const uint8_t> payload, int64_t now_ns);
  void on_server_text(const LinkPtr& l, SimUser& u, std::string_view text);
  void on_snapshot(SimUser& u, std::span<const uint8_t> b, int64_t now_ns);
  void on_echo_reply(SimUser& u, std::span<const uint8_t> b, int64_t now_ns);
  void on_voice(SimUser& u, std::span<const uint8_t> b, const protocol::SnapshotSummary& s, int64_t now_ns);
  void count_snapshot(SimUser& u, uint32_t tick, int64_t now_ns);
  void on_ack(SimUser& u, uint16_t ack, int64_t now_ns);

  // shard_pacer.cpp
  void start_sending(SimUser& u, const LinkPtr& l);
  void send_pose(SimUser& u, const LinkPtr& l, Clock::time_point now);
  void send_due_poses(Clock::time_point now);
  void send_voice(SimUser& u, const LinkPtr& l, int64_t now_ns);
  boost::asio::awaitable<void> pace();
  void say_goodbye(const LinkPtr& l, const SimUser& u);

  // shard_send.cpp
  void arm_watchdog(const LinkPtr& l, Clock::duration d);
  void broken(Link& l, const SimUser& u, const std::string& why);
  bool write(const LinkPtr& l, const SimUser& u, const uint8_t* p, size_t n);
  boost::asio::awaitable<void> flush_link(LinkPtr l, const SimUser& u);
  bool send_frame(const LinkPtr& l, const SimUser& u, uint8_t opcode, std::span<const uint8_t> payload);
  bool send_text(const LinkPtr& l, const SimUser& u, std::string_view text);
  void send_close(const LinkPtr& l, const SimUser& u, uint16_t code);
};

// Asynchronous steps return their error_code instead of throwing.
inline constexpr auto kTuple = boost::asio::as_tuple(boost::asio::use_awaitable);

inline std::string who(const SimUser& u) { return "user " + std::to_string(u.index); }

inline constexpr auto kCloseTimeout = std::chrono::seconds(5);    // close sent/received -> EOF
inline constexpr auto kConnectTimeout = std::chrono::seconds(20);  // a loaded machine is slow to accept

}  // namespace embody::sim
