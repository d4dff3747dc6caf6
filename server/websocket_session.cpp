#include "websocket_session.hpp"

#include <spdlog/spdlog.h>

#include "cluster_directory.hpp"
#include "jwt.hpp"
#include "message_json.hpp"
#include "message_parse.hpp"
#include "pose_frame.hpp"
#include "room.hpp"
#include "room_manager.hpp"
#include "session_registry.hpp"
#include "snapshot_pool.hpp"
#include "tracking_validation.hpp"
#include "user.hpp"

namespace embody::server {

namespace websocket = beast::websocket;
using protocol::protocol_error;

namespace {

constexpr size_t kMaxQueuedTexts = 1024;  // control messages waiting for a client that does not read
constexpr int kMaxErrorsPerSecond = 20;  // past this a client is closed: it is not a client we can help
constexpr auto kIdleTimeout = std::chrono::seconds(20);  // nothing heard this long: a half-open peer

TrackedPose to_tracked(bool valid, const protocol::TrackedPose& p) {
  TrackedPose t;
  t.valid = valid;
  t.position = vec3(p.position.x, p.position.y, p.position.z);
  t.rotation = quat_xyzw(p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w);
  return t;
}

double unix_ms() {
  using namespace std::chrono;
  return static_cast<double>(duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count());
}

protocol::ParseLimits parse_limits(const Limits& l) {
  protocol::ParseLimits p;
  p.max_json_bytes = l.max_json_bytes;
  p.max_json_depth = l.max_json_depth;
  p.max_name_bytes = l.max_name_bytes;
  p.max_room_bytes = l.max_name_bytes;
  return p;
}

}  // namespace

template <class Stream>
WebSocketSession<Stream>::WebSocketSession(Stream&& stream, ServerState& state)
    : ws_(std::move(stream)), state_(state), timer_(ws_.get_executor()) {}

template <class Stream>
WebSocketSession<Stream>::~WebSocketSession() {
  // Buffers still held go back to their room's pool (room_ keeps that pool alive until here).
  if (auto* p = pending_snapshot_.exchange(nullptr)) p->release();
  if (snapshot_in_flight_) snapshot_in_flight_->release();
}

template <class Stream>
void WebSocketSession<Stream>::run(beast::http::request<beast::http::string_body> req) {
  opened_at_ = Clock::now();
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
  // Beast drops a message over read_message_max without a word; leave headroom so that a
  // message a little over our own limit still gets a frame_too_large error before the close.
  if (state_.config.limits.socket_send_buffer) {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().set_option(
        net::socket_base::send_buffer_size(static_cast<int>(state_.config.limits.socket_send_buffer)), ignored);
  }
  ws_.read_message_max(std::max<size_t>(64 * 1024, 4 * state_.config.limits.max_frame_bytes));
  ws_.auto_fragment(false);
  ws_.async_accept(req, beast::bind_front_handler(&WebSocketSession::on_accept, shared_this()));
}

template <class Stream>
void WebSocketSession<Stream>::on_accept(beast::error_code ec) {
  if (ec) return fail(ec, "websocket accept");
  state_.metrics.connections_total.fetch_add(1, std::memory_order_relaxed);
  const auto open = state_.metrics.connections.fetch_add(1, std::memory_order_relaxed) + 1;
  counted_connection_ = true;
  state_.sessions->add(shared_this());
  if (state_.shutting_down) {
    start_close(websocket::close_code::going_away, "server is shutting down");
    return;
  }
  if (static_cast<size_t>(open) > state_.config.limits.max_connections) {
    refuse(protocol::make_error(protocol_error::too_many_connections,
                                "this server has its maximum of " + std::to_string(state_.config.limits.max_connections) +
                                    " connections; try again later"));
  }
  last_heard_ = Clock::now();
  timer_.expires_after(std::chrono::seconds(1));
  timer_.async_wait(beast::bind_front_handler(&WebSocketSession::on_timer, shared_this()));
  do_read();
}

template <class Stream>
void WebSocketSession<Stream>::do_read() {
  ws_.async_read(read_buffer_, beast::bind_front_handler(&WebSocketSession::on_read, shared_this()));
}

template <class Stream>
void WebSocketSession<Stream>::on_read(beast::error_code ec, size_t bytes) {
  if (ec == websocket::error::message_too_big || ec == websocket::error::buffer_overflow) {
    // Beast has already failed the stream: say why on the way out, as far as it can be said.
    state_.metrics.count_error(std::string(protocol::wire_code(protocol_error::frame_too_large)));
    return finish();
  }
  if (ec) {
    if (ec != websocket::error::closed) fail(ec, "websocket read");
    return finish();
  }
  last_heard_ = Clock::now();
  state_.metrics.frames_in.fetch_add(1, std::memory_order_relaxed);
  state_.metrics.bytes_in.fetch_add(bytes, std::memory_order_relaxed);
  auto data = read_buffer_.cdata();
  if (!closing_ && data.size() > state_.config.limits.max_frame_bytes) {
    refuse(protocol::make_error(protocol_error::frame_too_large,
                                "message of " + std::to_string(data.size()) + " bytes; the limit is " +
                                    std::to_string(state_.config.limits.max_frame_bytes)));
  } else if (!closing_) {
    if (ws_.got_text())
      handle_text(std::string_view(static_cast<const char*>(data.data()), data.size()));
    else
      handle_binary(std::span<const uint8_t>(static_cast<const uint8_t*>(data.data()), data.size()));
  }
  read_buffer_.consume(read_buffer_.size());
  do_read();
}

template <class Stream>
void WebSocketSession<Stream>::handle_text(std::string_view text) {
  auto parsed = protocol::parse_client_message(text, parse_limits(state_.config.limits));
  if (!parsed) return refuse(parsed.error());
  auto& msg = *parsed;
  if (!hello_done_ && !std::holds_alternative<protocol::Hello>(msg) && !std::holds_alternative<protocol::Ping>(msg) &&
      !std::holds_alternative<protocol::Bye>(msg))
    return refuse(protocol::make_error(protocol_error::hello_required,
                                       std::string(protocol::type_name(msg)) + ": say hello first"));
  if (auto* hello = std::get_if<protocol::Hello>(&msg)) {
    if (hello_done_) return refuse(protocol::make_error(protocol_error::already_joined, "hello: already said"));
    const Avatar* avatar = state_.avatars.find(hello->avatar);
    if (!avatar) {
      if (!hello->avatar.empty())
        return refuse(protocol::make_error(protocol_error::unknown_avatar,
                                           "hello.avatar: no avatar '" + hello->avatar + "' in /api/avatars"));
      avatar = state_.avatars.fallback();
      if (!avatar) return refuse(protocol::make_error(protocol_error::internal, "this server has no avatars"));
    }
    std::string name = hello->name;
    if (!state_.config.auth_secret.empty()) {
      if (!hello->token || hello->token->empty())
        return refuse(protocol::make_error(protocol_error::token_missing, "hello.token: this server requires a token"));
      auto claims = verify_token(*hello->token, state_.config.auth_secret, unix_ms() / 1000);
      if (!claims) return refuse(claims.error());
      claims_ = std::move(*claims);
      name = claims_->subject;  // the token, not the client, says who this is
      if (!claims_->allows(hello->room))
        return refuse(protocol::make_error(protocol_error::room_forbidden,
                                           "hello.room: the token does not grant room '" + hello->room + "'"));
    }
    user_ = std::make_shared<User>();
    user_->id = state_.next_user_id.fetch_add(1);
    user_->name = name;
    user_->avatar.store(avatar, std::memory_order_release);
    if (hello->height) user_->calibration.height = static_cast<float>(*hello->height);
    hello_done_ = true;
    return enter_room(hello->room);
  }
  if (auto* join = std::get_if<protocol::Join>(&msg)) {
    if (join_pending_) return refuse(protocol::make_error(protocol_error::already_joined, "join: a join is still under way"));
    if (in_room_ && room_ && room_->name() == join->room)
      return refuse(protocol::make_error(protocol_error::already_joined, "join.room: already in '" + join->room + "'"));
    if (claims_ && !claims_->allows(join->room))
      return refuse(protocol::make_error(protocol_error::room_forbidden,
                                         "join.room: the token does not grant room '" + join->room + "'"));
    leave_room();
    return enter_room(join->room);
  }
  if (auto* set = std::get_if<protocol::SetAvatar>(&msg)) {
    const Avatar* avatar = state_.avatars.find(set->avatar);
    if (!avatar)
      return refuse(protocol::make_error(protocol_error::unknown_avatar,
                                         "set_avatar.avatar: no avatar '" + set->avatar + "' in /api/avatars"));
    user_->avatar.store(avatar, std::memory_order_release);
    if (in_room_) room_->announce_avatar(user_->id, avatar->id);
    return;
  }
  if (auto* cal = std::get_if<protocol::Calibrate>(&msg)) {
    user_->requested_arm_span.store(cal->arm_span ? static_cast<float>(*cal->arm_span) : 0.0f);
    user_->requested_height.store(static_cast<float>(cal->height), std::memory_order_release);
    return;
  }
  if (auto* ping = std::get_if<protocol::Ping>(&msg)) {
    queue_text(std::make_shared<const std::string>(protocol::to_json(protocol::Pong{ping->t, unix_ms()})));
    return;
  }
  if (std::holds_alternative<protocol::Bye>(msg)) {
    leave_room();
    start_close(websocket::close_code::normal, "bye");
  }
}

template <class Stream>
void WebSocketSession<Stream>::handle_binary(std::span<const uint8_t> frame) {
  if (!hello_done_) return refuse(protocol::make_error(protocol_error::hello_required, "pose frame: say hello first"));
  protocol::PoseLimits limits;
  limits.max_radius = state_.config.limits.max_tracking_radius_m;
  auto decoded = protocol::decode_pose(frame, limits);
  if (!decoded) return refuse(decoded.error());
  // Pose rate: a token bucket refilled at max_pose_rate with a quarter second of burst.
  const auto now = Clock::now();
  const double rate = state_.config.limits.max_pose_rate;
  const double burst = std::max(4.0, rate / 4.0);
  if (pose_refill_at_ == Clock::time_point{}) pose_tokens_ = burst;
  else pose_tokens_ = std::min(burst, pose_tokens_ + rate * std::chrono::duration<double>(now - pose_refill_at_).count());
  pose_refill_at_ = now;
  if (pose_tokens_ < 1.0) {
    if (now - last_rate_error_ > std::chrono::seconds(1)) {
      last_rate_error_ = now;
      refuse(protocol::make_error(protocol_error::pose_rate, "pose frames arrive faster than " +
                                                                 std::to_string(static_cast<int>(rate)) + " per second; extra frames are dropped"));
    }
    return;
  }
  pose_tokens_ -= 1.0;
  const auto& p = *decoded;
  PoseInput in;
  in.seq = p.seq;
  in.frame.head = to_tracked(p.head_valid(), p.head);
  in.frame.left = to_tracked(p.left_valid(), p.left);
  in.frame.right = to_tracked(p.right_valid(), p.right);
  in.frame.left_grip = p.buttons.left_grip;
  in.frame.left_trigger = p.buttons.left_trigger;
  in.frame.right_grip = p.buttons.right_grip;
  in.frame.right_trigger = p.buttons.right_trigger;
  // The solver's own plausibility checks (hands within reach of the head, head above the floor).
  TrackingCheck check = validate_tracking(in.frame);
  TrackedPart part;
  TrackingReject why;
  if (check.first_rejected(part, why))
    refuse(protocol::make_error(protocol_error::pose_invalid, "pose." + std::string(part_name(part)) + ": " +
                                                                  std::string(reject_name(why)) + "; that pose is ignored"));
  in.tracked_flags = (in.frame.head.valid ? 1 : 0) | (in.frame.left.valid ? 2 : 0) | (in.frame.right.valid ? 4 : 0);
  user_->pose.publish(in);
}

template <class Stream>
void WebSocketSession<Stream>::refuse(const protocol::Error& error) {
  state_.metrics.count_error(std::string(protocol::wire_code(error.code)));
  protocol::ErrorMessage msg = protocol::to_message(error);
  uint16_t close = error.fatal() ? error.close_code() : 0;
  if (!close && over_error_budget()) {
    msg.fatal = true;
    msg.message += " (more than " + std::to_string(kMaxErrorsPerSecond) + " errors in a second: closing)";
    close = websocket::close_code::policy_error;
  }
  queue_text(std::make_shared<const std::string>(protocol::to_json(msg)));
  if (close) {
    leave_room();
    start_close(close, std::string(protocol::wire_code(error.code)));
  }
}

template <class Stream>
bool WebSocketSession<Stream>::over_error_budget() {
  const auto now = Clock::now();
  if (now - error_window_ > std::chrono::seconds(1)) {
    error_window_ = now;
    errors_this_second_ = 0;
  }
  return ++errors_this_second_ > kMaxErrorsPerSecond;
}

template <class Stream>
void WebSocketSession<Stream>::enter_room(const std::string& room_name) {
  if (state_.cluster && !state_.rooms->hosts(room_name)) {
    // Ask the directory who owns the room (off this strand: Redis is never waited on here).
    join_pending_ = true;
    state_.cluster->claim(room_name, [self = shared_this(), room_name](Claim claim) {
      net::dispatch(self->ws_.get_executor(), [self, room_name, claim = std::move(claim)] {
        self->join_pending_ = false;
        if (self->closing_) return;
        if (claim.outcome == ClaimOutcome::elsewhere) return self->redirect(claim.url);
        self->join_local(room_name);
      });
    });
    return;
  }
  join_local(room_name);
}

template <class Stream>
void WebSocketSession<Stream>::redirect(const std::string& url) {
  state_.metrics.redirects.fetch_add(1, std::memory_order_relaxed);
  queue_text(std::make_shared<const std::string>(protocol::to_json(protocol::Redirect{url})));
  start_close(websocket::close_code::normal, "redirect");
}

template <class Stream>
void WebSocketSession<Stream>::join_local(const std::string& room_name) {
  auto room = state_.rooms->get_or_create(room_name);
  if (!room)
    return refuse(protocol::make_error(protocol_error::too_many_rooms,
                                       "hello.room: this server has its maximum of " +
                                           std::to_string(state_.config.limits.max_rooms) + " rooms"));
  join_pending_ = true;
  room->join(shared_this(), user_);
}

template <class Stream>
void WebSocketSession<Stream>::joined(std::shared_ptr<Room> room, std::string welcome) {
  net::dispatch(ws_.get_executor(), [self = shared_this(), room = std::move(room), welcome = std::move(welcome)]() mutable {
    self->join_pending_ = false;
    self->room_ = std::move(room);
    self->in_room_ = true;
    self->queue_text(std::make_shared<const std::string>(std::move(welcome)));
    if (self->closing_) self->leave_room();  // closed while the join was on its way
  });
}

template <class Stream>
void WebSocketSession<Stream>::refuse_join(protocol::Error error) {
  net::dispatch(ws_.get_executor(), [self = shared_this(), error = std::move(error)] {
    self->join_pending_ = false;
    self->refuse(error);
  });
}

template <class Stream>
void WebSocketSession<Stream>::leave_room() {
  if (in_room_ && room_ && user_) room_->leave(user_->id);
  in_room_ = false;
}

template <class Stream>
void WebSocketSession<Stream>::send_text(std::shared_ptr<const std::string> text) {
  net::dispatch(ws_.get_executor(), [self = shared_this(), text = std::move(text)]() mutable {
    self->queue_text(std::move(text));
  });
}

// A client that does not take what is written to it: counted, logged, and dropped without a
// close frame (nothing more can be written to it, not even an error).
template <class Stream>
void WebSocketSession<Stream>::close_stalled(const std::string& why) {
  state_.metrics.stalled_closed.fetch_add(1, std::memory_order_relaxed);
  state_.metrics.count_error(std::string(protocol::wire_code(protocol_error::stalled)));
  spdlog::info("closing user {}: {}", user_ ? user_->id : 0, why);
  leave_room();
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().close(ignored);
  finish();
}

template <class Stream>
void WebSocketSession<Stream>::queue_text(std::shared_ptr<const std::string> text) {
  // Once a close is decided, nothing more goes out but the close frame: the fatal error or the
  // redirect was queued just before, and a peer_left posted by a room during a shutdown must not
  // slip in between it and the close. Dropped, and not counted as another stall.
  if (finished_ || closing_) return;
  if (text_queue_.size() >= kMaxQueuedTexts) {
    // A client that asks (pings) but never reads: its answers would pile up without bound.
    return close_stalled(std::to_string(text_queue_.size()) + " control messages unread");
  }
  text_queue_.push_back(std::move(text));
  maybe_write();
}

template <class Stream>
void WebSocketSession<Stream>::offer_snapshot(SnapshotBuffer* buffer) {
  // Latest wins: a snapshot this client has not started writing yet is replaced, never queued.
  if (auto* old = pending_snapshot_.exchange(buffer, std::memory_order_acq_rel)) {
    old->release();
    state_.metrics.snapshots_replaced.fetch_add(1, std::memory_order_relaxed);
  }
  if (!wake_posted_.exchange(true, std::memory_order_acq_rel))
    net::post(ws_.get_executor(), [self = shared_this()] {
      self->wake_posted_.store(false, std::memory_order_release);
      self->maybe_write();
    });
}

template <class Stream>
void WebSocketSession<Stream>::maybe_write() {
  if (writing_ || finished_) return;
  if (!text_queue_.empty()) {
    text_in_flight_ = std::move(text_queue_.front());
    text_queue_.pop_front();
    writing_ = true;
    write_started_ = Clock::now();
    ws_.text(true);
    ws_.async_write(net::buffer(*text_in_flight_),
                    beast::bind_front_handler(&WebSocketSession::on_write, shared_this(), false));
    return;
  }
  if (close_after_drain_) {
    const uint16_t code = close_after_drain_;
    close_after_drain_ = 0;
    writing_ = true;
    ws_.async_close(websocket::close_reason(static_cast<websocket::close_code>(code), close_reason_), [self = shared_this()](beast::error_code ec) {
      self->writing_ = false;
      if (ec) fail(ec, "websocket close");
    });
    return;
  }
  if (closing_) return;
  if (SnapshotBuffer* s = pending_snapshot_.exchange(nullptr, std::memory_order_acq_rel)) {
    snapshot_in_flight_ = s;
    writing_ = true;
    write_started_ = Clock::now();
    ws_.binary(true);
    ws_.async_write(net::buffer(s->data(), s->size()),
                    beast::bind_front_handler(&WebSocketSession::on_write, shared_this(), true));
  }
}

template <class Stream>
void WebSocketSession<Stream>::on_write(bool snapshot, beast::error_code ec, size_t bytes) {
  writing_ = false;
  if (snapshot) {
    snapshot_in_flight_->release();
    snapshot_in_flight_ = nullptr;
    state_.metrics.snapshots_sent.fetch_add(1, std::memory_order_relaxed);
  } else {
    text_in_flight_.reset();
  }
  if (ec) {
    fail(ec, "websocket write");
    return finish();
  }
  state_.metrics.frames_out.fetch_add(1, std::memory_order_relaxed);
  state_.metrics.bytes_out.fetch_add(bytes, std::memory_order_relaxed);
  maybe_write();
}

template <class Stream>
void WebSocketSession<Stream>::shut_down() {
  net::dispatch(ws_.get_executor(), [self = shared_this()] {
    if (self->closing_) return;
    self->refuse(protocol::make_error(protocol_error::server_shutdown, "the server is shutting down"));
  });
}

template <class Stream>
void WebSocketSession<Stream>::start_close(uint16_t code, std::string reason) {
  if (closing_) return;
  closing_ = true;
  close_after_drain_ = code;
  close_reason_ = std::move(reason);
  maybe_write();
}

template <class Stream>
void WebSocketSession<Stream>::on_timer(beast::error_code ec) {
  if (ec || finished_) return;
  const auto now = Clock::now();
  const auto stall = std::chrono::milliseconds(state_.config.limits.stall_timeout_ms);
  if (writing_ && now - write_started_ > stall) {
    // The client stopped reading: nothing more can be written to it, not even an error.
    return close_stalled("no write drained for " + std::to_string(stall.count()) + " ms");
  }
  if (now - last_heard_ > kIdleTimeout) {
    // Nothing at all (not even a pong) for the whole idle time: a half-open peer.
    spdlog::info("closing user {}: nothing heard for {} s", user_ ? user_->id : 0,
                 std::chrono::duration_cast<std::chrono::seconds>(kIdleTimeout).count());
    leave_room();
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
    return finish();
  }
  if (now - last_heard_ > kIdleTimeout / 2 && now - last_ping_ > kIdleTimeout / 2 && !ping_in_flight_ && !closing_) {
    ping_in_flight_ = true;  // Beast allows one ping at a time
    last_ping_ = now;
    ws_.async_ping({}, [self = shared_this()](beast::error_code) { self->ping_in_flight_ = false; });
  }
  if (!hello_done_ && !closing_ && now - opened_at_ > std::chrono::milliseconds(state_.config.limits.hello_timeout_ms))
    refuse(protocol::make_error(protocol_error::hello_timeout, "no hello within " +
                                                                   std::to_string(state_.config.limits.hello_timeout_ms) + " ms"));
  timer_.expires_after(std::chrono::milliseconds(250));
  timer_.async_wait(beast::bind_front_handler(&WebSocketSession::on_timer, shared_this()));
}

template <class Stream>
void WebSocketSession<Stream>::finish() {
  if (finished_) return;
  finished_ = true;
  leave_room();
  beast::error_code ignored;
  timer_.cancel(ignored);
  if (counted_connection_) state_.metrics.connections.fetch_sub(1, std::memory_order_relaxed);
  counted_connection_ = false;
  state_.sessions->remove(this);
}

template class WebSocketSession<PlainStream>;
template class WebSocketSession<TlsStream>;

}  // namespace embody::server
