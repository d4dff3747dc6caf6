// WsConnection's member definitions, included by exactly the two files that instantiate it
// (ws_connection_plain.cpp, ws_connection_tls.cpp): one stream type per translation unit, so the
// two heaviest instantiations of the build compile side by side instead of one after the other.
#pragma once

#include "net/ws_connection.hpp"

#include <spdlog/spdlog.h>

#include "app/config.hpp"
#include "app/metrics.hpp"
#include <embody/protocol/protocol_error.hpp>
#include "session/client_session.hpp"

namespace embody::server {

namespace websocket = beast::websocket;

namespace {

constexpr size_t kMaxQueuedTexts = 1024;  // control messages waiting for a client that does not read
constexpr auto kIdleTimeout = std::chrono::seconds(20);  // nothing heard this long: a half-open peer
constexpr auto kTimerPeriod = std::chrono::milliseconds(250);

}  // namespace

template <class Stream>
WsConnection<Stream>::WsConnection(Stream&& stream, ConnectionContext ctx, ConnectionSlot slot)
    : ws_(std::move(stream)), ctx_(ctx), slot_(std::move(slot)),
      session_(std::make_shared<ClientSession>(ws_.get_executor(), ctx.session, slot_.group())),
      timer_(ws_.get_executor()) {}

template <class Stream>
WsConnection<Stream>::~WsConnection() = default;

template <class Stream>
void WsConnection<Stream>::run(beast::http::request<beast::http::string_body> req) {
  session_->attach(this->weak_from_this());
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(beast::http::field::server, "embody"); }));
  // Half-open connections: on_timer pings after half the idle time and drops the peer if nothing
  // at all came back by the end of it. Not Beast's idle timeout: that one re-arms a timer on every
  // frame read (a cancel, a handler and a new wait per pose frame).
  websocket::stream_base::timeout t = websocket::stream_base::timeout::suggested(beast::role_type::server);
  t.idle_timeout = websocket::stream_base::none();
  t.keep_alive_pings = false;
  ws_.set_option(t);
  ws_.control_callback([this](websocket::frame_type, beast::string_view) { last_heard_ = Clock::now(); });
  if (ctx_.limits.socket_send_buffer) {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().set_option(
        net::socket_base::send_buffer_size(static_cast<int>(ctx_.limits.socket_send_buffer)), ignored);
  }
  // Beast drops a message over read_message_max without a word; leave headroom so that a
  // message a little over our own limit still gets a frame_too_large error before the close.
  ws_.read_message_max(std::max<size_t>(64 * 1024, 4 * ctx_.limits.max_frame_bytes));
  ws_.auto_fragment(false);
  ws_.async_accept(req, beast::bind_front_handler(&WsConnection::on_accept, this->shared_from_this()));
}

template <class Stream>
void WsConnection<Stream>::on_accept(beast::error_code ec) {
  if (ec) return fail(ec, "websocket accept");
  ctx_.metrics.connections_total.fetch_add(1, std::memory_order_relaxed);
  ctx_.metrics.connections.fetch_add(1, std::memory_order_relaxed);
  counted_ = true;
  last_heard_ = Clock::now();
  timer_.expires_after(kTimerPeriod);
  timer_.async_wait(beast::bind_front_handler(&WsConnection::on_timer, this->shared_from_this()));
  // An upgrade past max-connections-per-ip came with its HTTP slot, not a WebSocket one.
  const bool over_address_cap = slot_.kind() != SlotKind::websocket;
  if (over_address_cap) ctx_.metrics.refused_ws_per_ip.fetch_add(1, std::memory_order_relaxed);
  session_->on_open(over_address_cap);
  do_read();
}

template <class Stream>
void WsConnection<Stream>::do_read() {
  ws_.async_read(read_buffer_, beast::bind_front_handler(&WsConnection::on_read, this->shared_from_this()));
}

template <class Stream>
void WsConnection<Stream>::on_read(beast::error_code ec, size_t bytes) {
  if (ec == websocket::error::message_too_big || ec == websocket::error::buffer_overflow) {
    // Beast has already failed the stream: nothing more can be said to the client.
    ctx_.metrics.count_error(std::string(protocol::wire_code(protocol::protocol_error::frame_too_large)));
    return finish();
  }
  if (ec) {
    if (ec != websocket::error::closed) fail(ec, "websocket read");
    return finish();
  }
  last_heard_ = Clock::now();
  ctx_.metrics.frames_in.fetch_add(1, std::memory_order_relaxed);
  ctx_.metrics.bytes_in.fetch_add(bytes, std::memory_order_relaxed);
  auto data = read_buffer_.cdata();
  if (data.size() > ctx_.limits.max_frame_bytes)
    session_->on_oversized(data.size());
  else if (ws_.got_text())
    session_->on_text(std::string_view(static_cast<const char*>(data.data()), data.size()));
  else
    session_->on_binary(std::span<const uint8_t>(static_cast<const uint8_t*>(data.data()), data.size()));
  read_buffer_.consume(read_buffer_.size());
  do_read();
}

template <class Stream>
void WsConnection<Stream>::send_text(std::shared_ptr<const std::string> text) {
  // Once a close is decided, nothing more goes out but the close frame: the fatal error or the
  // redirect was queued just before it. Dropped, and not counted as another stall.
  if (finished_ || close_code_) return;
  if (text_queue_.size() >= kMaxQueuedTexts) {
    // A client that asks (pings) but never reads: its answers would pile up without bound.
    return drop(std::to_string(text_queue_.size()) + " control messages unread", true);
  }
  text_queue_.push_back(std::move(text));
  maybe_write();
}

template <class Stream>
void WsConnection<Stream>::close(uint16_t code, std::string reason) {
  if (finished_ || close_code_) return;
  close_code_ = code;
  close_reason_ = std::move(reason);
  maybe_write();
}

template <class Stream>
void WsConnection<Stream>::maybe_write() {
  if (writing_ || finished_) return;
  if (!text_queue_.empty()) {
    text_in_flight_ = std::move(text_queue_.front());
    text_queue_.pop_front();
    writing_ = true;
    write_started_ = Clock::now();
    ws_.text(true);
    ws_.async_write(net::buffer(*text_in_flight_),
                    beast::bind_front_handler(&WsConnection::on_write, this->shared_from_this(), false));
    return;
  }
  if (close_code_) {
    if (close_sent_) return;
    close_sent_ = true;
    writing_ = true;
    write_started_ = Clock::now();
    ws_.async_close(websocket::close_reason(static_cast<websocket::close_code>(close_code_), close_reason_),
                    [self = this->shared_from_this()](beast::error_code ec) {
                      self->writing_ = false;
                      if (ec) fail(ec, "websocket close");
                    });
    return;
  }
  if (SnapshotRef s = session_->take_snapshot()) {
    snapshot_in_flight_ = std::move(s);
    // One message per tick: the snapshot, and for a session with "voice" the others' voice
    // records, gathered from the room's buffer (no copy, nothing encoded for this recipient).
    snapshot_parts_ = session_->parts_of(snapshot_in_flight_);
    for (size_t i = 0; i < snapshot_buffers_.size(); ++i) {
      const auto part = i < snapshot_parts_.count ? snapshot_parts_.parts[i] : std::span<const uint8_t>();
      snapshot_buffers_[i] = net::const_buffer(part.data(), part.size());
    }
    writing_ = true;
    write_started_ = Clock::now();
    ws_.binary(true);
    ws_.async_write(snapshot_buffers_, beast::bind_front_handler(&WsConnection::on_write, this->shared_from_this(), true));
  }
}

template <class Stream>
void WsConnection<Stream>::on_write(bool snapshot, beast::error_code ec, size_t bytes) {
  writing_ = false;
  if (snapshot) {
    snapshot_in_flight_.reset();
    ctx_.metrics.snapshots_sent.fetch_add(1, std::memory_order_relaxed);
    if (!ec && snapshot_parts_.voice_records) {
      ctx_.metrics.voice_relayed.fetch_add(snapshot_parts_.voice_records, std::memory_order_relaxed);
      ctx_.metrics.voice_relayed_bytes.fetch_add(snapshot_parts_.voice_bytes, std::memory_order_relaxed);
    }
  } else {
    text_in_flight_.reset();
  }
  if (ec) {
    fail(ec, "websocket write");
    return finish();
  }
  ctx_.metrics.frames_out.fetch_add(1, std::memory_order_relaxed);
  ctx_.metrics.bytes_out.fetch_add(bytes, std::memory_order_relaxed);
  maybe_write();
}

template <class Stream>
void WsConnection<Stream>::on_timer(beast::error_code ec) {
  if (ec || finished_) return;
  const auto now = Clock::now();
  const auto stall = std::chrono::milliseconds(ctx_.limits.stall_timeout_ms);
  if (writing_ && now - write_started_ > stall)
    return drop("no write drained for " + std::to_string(stall.count()) + " ms", true);
  if (now - last_heard_ > kIdleTimeout)
    return drop("nothing heard for " + std::to_string(std::chrono::duration_cast<std::chrono::seconds>(kIdleTimeout).count()) + " s",
                false);
  if (now - last_heard_ > kIdleTimeout / 2 && now - last_ping_ > kIdleTimeout / 2 && !ping_in_flight_ && !close_code_) {
    ping_in_flight_ = true;  // Beast allows one ping at a time
    last_ping_ = now;
    ws_.async_ping({}, [self = this->shared_from_this()](beast::error_code) { self->ping_in_flight_ = false; });
  }
  session_->on_timer(now);
  timer_.expires_after(kTimerPeriod);
  timer_.async_wait(beast::bind_front_handler(&WsConnection::on_timer, this->shared_from_this()));
}

// A client that does not take what is written to it (or is silent): counted, logged, and dropped
// without a close frame (nothing more can be written to it, not even an error).
template <class Stream>
void WsConnection<Stream>::drop(const std::string& why, bool stalled) {
  if (finished_) return;
  if (stalled) {
    ctx_.metrics.stalled_closed.fetch_add(1, std::memory_order_relaxed);
    ctx_.metrics.count_error(std::string(protocol::wire_code(protocol::protocol_error::stalled)));
  }
  spdlog::info("closing user {}: {}", session_->user_id(), why);
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().close(ignored);
  finish();
}

template <class Stream>
void WsConnection<Stream>::finish() {
  if (finished_) return;
  finished_ = true;
  beast::error_code ignored;
  timer_.cancel(ignored);
  if (counted_) ctx_.metrics.connections.fetch_sub(1, std::memory_order_relaxed);
  counted_ = false;
  text_queue_.clear();
  session_->on_transport_closed();
  slot_.release();  // the socket is done: its address may open another
}

}  // namespace embody::server
