// One WebSocket client: reads control messages and pose frames, writes control messages and the
// room's snapshots. Owns exactly one write path: control messages queue (they are rare and must
// all arrive), snapshots do not (at most one pending; a newer one replaces it). Every handler runs
// on the session's strand, except offer_snapshot and send_text, which any thread may call.
#pragma once

#include <atomic>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "jwt.hpp"
#include "net.hpp"
#include "protocol_error.hpp"
#include "server_state.hpp"

namespace embody::server {

class Room;
class SnapshotBuffer;
struct User;

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(tcp::socket&& socket, ServerState& state);
  ~WebSocketSession();

  void run(beast::http::request<beast::http::string_body> req);

  // Any thread: queue a control message (shared, so a broadcast encodes once).
  void send_text(std::shared_ptr<const std::string> text);
  // Any thread (the room's tick): the newest snapshot; takes over one reference of `buffer`.
  void offer_snapshot(SnapshotBuffer* buffer);
  // The room's strand: the join went through (welcome text) or was refused.
  void joined(std::shared_ptr<Room> room, std::string welcome);
  void refuse_join(protocol::Error error);
  // Any thread: a server_shutdown error, then close 1001.
  void shut_down();

 private:
  using Clock = std::chrono::steady_clock;

  void on_accept(beast::error_code ec);
  void do_read();
  void on_read(beast::error_code ec, size_t bytes);
  void handle_text(std::string_view text);
  void handle_binary(std::span<const uint8_t> frame);
  void refuse(const protocol::Error& error);
  bool over_error_budget();
  void enter_room(const std::string& room_name);
  void join_local(const std::string& room_name);
  void redirect(const std::string& url);
  void leave_room();

  void queue_text(std::shared_ptr<const std::string> text);
  void maybe_write();
  void on_write(bool snapshot, beast::error_code ec, size_t bytes);
  void start_close(uint16_t code, std::string reason);
  void on_timer(beast::error_code ec);
  void finish();

  beast::websocket::stream<beast::tcp_stream> ws_;
  ServerState& state_;
  beast::flat_buffer read_buffer_;
  net::steady_timer timer_;

  // Write side (strand).
  std::deque<std::shared_ptr<const std::string>> text_queue_;
  std::shared_ptr<const std::string> text_in_flight_;
  SnapshotBuffer* snapshot_in_flight_ = nullptr;
  bool writing_ = false;
  Clock::time_point write_started_{};
  uint16_t close_after_drain_ = 0;
  std::string close_reason_;
  bool closing_ = false;
  bool finished_ = false;
  // Cross-thread snapshot hand-off.
  std::atomic<SnapshotBuffer*> pending_snapshot_{nullptr};
  std::atomic<bool> wake_posted_{false};

  // Session state (strand).
  std::shared_ptr<User> user_;
  std::shared_ptr<Room> room_;          // kept after leaving: its snapshot pool outlives our buffers
  bool in_room_ = false;
  bool join_pending_ = false;
  bool hello_done_ = false;
  Clock::time_point opened_at_;
  Clock::time_point last_heard_{};      // the last frame of any kind from the client (idle check)
  Clock::time_point last_ping_{};       // keep-alive pings: one per half idle time
  bool ping_in_flight_ = false;
  // Pose rate (token bucket) and error budget.
  double pose_tokens_ = 0;
  Clock::time_point pose_refill_at_{};
  Clock::time_point last_rate_error_{};
  int errors_this_second_ = 0;
  Clock::time_point error_window_{};
  bool counted_connection_ = false;
  std::optional<TokenClaims> claims_;   // with --auth-secret: what the hello's token granted
};

}  // namespace embody::server
