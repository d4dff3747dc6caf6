// One WebSocket connection, the transport under a ClientSession: bytes in (messages handed to
// the session), bytes out (one write path), keep-alive, stall and idle detection, the close.
// Knows nothing of the protocol's meaning.
//
// Ownership rules:
// - Everything runs on the connection's strand; the session it owns runs on the same strand.
// - One write at a time. Control messages queue (they are rare and must all arrive; at most
//   kMaxQueuedTexts for a client that does not read); snapshots never queue: the session holds at
//   most one (latest wins) and the write path takes it when nothing else is waiting.
// - Once close() was called nothing goes out but the queued texts and the close frame.
// - A template on the byte stream (PlainStream for ws, TlsStream for wss), instantiated for both
//   in ws_connection_plain.cpp and ws_connection_tls.cpp; rooms see only the session.
// - It holds its connection slot (net/connection_limiter.hpp) until the socket is done: a
//   WebSocket slot of its address group, or, when the upgrade was past max-connections-per-ip,
//   the HTTP slot it came with (the session then refuses it with too_many_connections).
#pragma once

#include <boost/asio/steady_timer.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <array>
#include <chrono>
#include <deque>
#include <memory>
#include <string>

#include "net/connection_context.hpp"
#include "net/connection_limiter.hpp"
#include "net/net.hpp"
#include "net/streams.hpp"
#include "rooms/snapshot_parts.hpp"
#include "rooms/snapshot_pool.hpp"
#include "session/session_transport.hpp"

namespace embody::server {

class ClientSession;

template <class Stream>
class WsConnection final : public SessionTransport, public std::enable_shared_from_this<WsConnection<Stream>> {
 public:
  // `stream` is the connection the upgrade request came on (for TLS: already handshaken);
  // `slot` its place (a WebSocket slot, or the HTTP one of an upgrade refused per address).
  WsConnection(Stream&& stream, ConnectionContext ctx, ConnectionSlot slot);
  ~WsConnection() override;

  void run(beast::http::request<beast::http::string_body> req);

  // SessionTransport (the strand).
  void send_text(std::shared_ptr<const std::string> text) override;
  void close(uint16_t code, std::string reason) override;
  void wake() override { maybe_write(); }

 private:
  using Clock = std::chrono::steady_clock;

  void on_accept(beast::error_code ec);
  void do_read();
  void on_read(beast::error_code ec, size_t bytes);
  void maybe_write();
  void on_write(bool snapshot, beast::error_code ec, size_t bytes);
  void on_timer(beast::error_code ec);
  void drop(const std::string& why, bool stalled);
  void finish();

  beast::websocket::stream<Stream> ws_;
  ConnectionContext ctx_;
  ConnectionSlot slot_;
  std::shared_ptr<ClientSession> session_;
  beast::flat_buffer read_buffer_;
  net::steady_timer timer_;

  std::deque<std::shared_ptr<const std::string>> text_queue_;
  std::shared_ptr<const std::string> text_in_flight_;
  SnapshotRef snapshot_in_flight_;
  SnapshotParts snapshot_parts_;                           // its slices, valid while it is held
  std::array<net::const_buffer, 4> snapshot_buffers_{};    // the same, for the gather write
  bool writing_ = false;
  Clock::time_point write_started_{};
  uint16_t close_code_ = 0;             // non-zero: close decided; the frame follows the queued texts
  bool close_sent_ = false;
  std::string close_reason_;
  bool finished_ = false;
  bool counted_ = false;                // in the connections gauge
  Clock::time_point last_heard_{};      // the last frame of any kind from the client (idle check)
  Clock::time_point last_ping_{};       // keep-alive pings: one per half idle time
  bool ping_in_flight_ = false;
};

// Defined and instantiated in ws_connection.cpp.
extern template class WsConnection<PlainStream>;
extern template class WsConnection<TlsStream>;

}  // namespace embody::server
