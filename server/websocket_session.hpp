// One WebSocket client: reads control messages and pose frames, writes control messages and the
// room's snapshots. Owns exactly one write path: control messages queue (they are rare and must
// all arrive), snapshots do not (at most one pending; a newer one replaces it). Every handler runs
// on the session's strand, except offer_snapshot and send_text, which any thread may call.
// A template on the byte stream (PlainStream for ws, TlsStream for wss), instantiated for both in
// websocket_session.cpp; rooms and the registry hold it as a ClientSession.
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

#include "client_session.hpp"
#include "jwt.hpp"
#include "net.hpp"
#include "protocol_error.hpp"
#include "server_state.hpp"
#include "streams.hpp"

namespace embody::server {

struct User;

template <class Stream>
class WebSocketSession final : public ClientSession {
 public:
  // `stream` is the connection the upgrade request came on (for TLS: already handshaken).
  WebSocketSession(Stream&& stream, ServerState& state);
  ~WebSocketSession() override;

  void run(beast::http::request<beast::http::string_body> req);

  void send_text(std::shared_ptr<const std::string> text) override;
  void offer_snapshot(SnapshotBuffer* buffer) override;
  void joined(std::shared_ptr<Room> room, std::string welcome) override;
  void refuse_join(protocol::Error error) override;
  void shut_down() override;

 private:
  using Clock = std::chrono::steady_clock;

  // shared_from_this() as this type, for handlers bound to our own members.
  std::shared_ptr<WebSocketSession> shared_this() { return std::static_pointer_cast<WebSocketSession>(shared_from_this()); }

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
  void close_stalled(const std::string& why);
  void finish();

  beast::websocket::stream<Stream> ws_;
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

// Defined and instantiated in websocket_session.cpp.
extern template class WebSocketSession<PlainStream>;
extern template class WebSocketSession<TlsStream>;

}  // namespace embody::server
