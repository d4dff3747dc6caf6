#include "session/client_session.hpp"

#include <boost/asio/post.hpp>
#include <algorithm>
#include <spdlog/spdlog.h>

#include "avatars/avatar_registry.hpp"
#include "avatars/avatar_uploads.hpp"
#include "app/config.hpp"
#include "app/metrics.hpp"
#include "cluster/cluster_directory.hpp"
#include <embody/protocol/message_json.hpp>
#include <embody/protocol/message_parse.hpp>
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/voice_frame.hpp>
#include "rooms/room.hpp"
#include "rooms/room_manager.hpp"
#include "rooms/user.hpp"
#include "session/rate_table.hpp"
#include "session/session_registry.hpp"
#include <embody/ik/tracking_validation.hpp>

namespace embody::server {

namespace net = boost::asio;
using protocol::make_error;
using protocol::protocol_error;

namespace {

// WebSocket close codes the session itself uses (protocol::close_code has the error ones).
constexpr uint16_t kCloseNormal = 1000;
constexpr uint16_t kCloseGoingAway = 1001;
constexpr uint16_t kClosePolicy = 1008;

TrackedPose to_tracked(bool valid, const protocol::DevicePose& p) {
  TrackedPose t;
  t.valid = valid;
  t.position = vec3(p.position.x, p.position.y, p.position.z);
  t.rotation = quat_xyzw(p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w);
  return t;
}

double unix_seconds() {
  using namespace std::chrono;
  return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count() / 1000.0;
}

protocol::ParseLimits parse_limits(const Limits& l) {
  protocol::ParseLimits p;
  p.max_json_bytes = l.max_json_bytes;
  p.max_json_depth = l.max_json_depth;
  p.max_name_bytes = l.max_name_bytes;
  p.max_room_bytes = l.max_name_bytes;
  return p;
}

MessageKind kind_of(const protocol::ClientMessage& msg) {
  if (std::holds_alternative<protocol::Hello>(msg)) return MessageKind::hello;
  if (std::holds_alternative<protocol::Join>(msg)) return MessageKind::join;
  if (std::holds_alternative<protocol::SetAvatar>(msg)) return MessageKind::set_avatar;
  if (std::holds_alternative<protocol::Calibrate>(msg)) return MessageKind::calibrate;
  if (std::holds_alternative<protocol::Ping>(msg)) return MessageKind::ping;
  return MessageKind::bye;
}

std::optional<InputKind> input_kind(MessageKind kind) {
  switch (kind) {
    case MessageKind::hello: return InputKind::hello;
    case MessageKind::join: return InputKind::join;
    case MessageKind::set_avatar: return InputKind::set_avatar;
    case MessageKind::calibrate: return InputKind::calibrate;
    case MessageKind::ping: return InputKind::ping;
    case MessageKind::pose: return InputKind::pose;
    case MessageKind::bye: return std::nullopt;  // always honoured
  }
  return std::nullopt;
}

}  // namespace

ClientSession::ClientSession(net::any_io_executor strand, SessionContext context, AddressGroup peer)
    : strand_(std::move(strand)), ctx_(context), peer_(peer),
      policy_(context.limits.max_pose_rate, context.limits.max_voice_rate) {}

ClientSession::~ClientSession() { wear(nullptr); }

// Counts who wears what, so that an upload someone wears is never evicted (avatars/avatar_uploads).
// Counted first and looked up again after: an eviction between the lookup and the count unlisted
// it, and this session then wears nothing new (false).
bool ClientSession::wear(const Avatar* avatar) {
  if (avatar) {
    avatar->wearers.fetch_add(1);
    if (ctx_.avatars.find(avatar->id) != avatar) {
      avatar->wearers.fetch_sub(1);
      return false;
    }
  }
  if (avatar_) avatar_->wearers.fetch_sub(1);
  avatar_ = avatar;
  return true;
}

void ClientSession::attach(std::weak_ptr<SessionTransport> transport) { transport_ = std::move(transport); }

double ClientSession::now_seconds() const {
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

// --- Transport events --------------------------------------------------------------------------

void ClientSession::on_open(bool over_address_cap) {
  opened_at_ = Clock::now();
  ctx_.sessions.add(shared_from_this());
  if (ctx_.shutting_down) return close_with(kCloseGoingAway, "server is shutting down");
  if (over_address_cap)
    return refuse(make_error(protocol_error::too_many_connections,
                             "this address (" + peer_.to_string() + ") has its maximum of " +
                                 std::to_string(ctx_.limits.max_connections_per_ip) +
                                 " open connections (max-connections-per-ip); close one or try again later"));
  if (static_cast<size_t>(ctx_.metrics.connections.load()) > ctx_.limits.max_connections)
    refuse(make_error(protocol_error::too_many_connections,
                      "this server has its maximum of " + std::to_string(ctx_.limits.max_connections) +
                          " connections; try again later"));
}

void ClientSession::on_text(std::string_view text) {
  if (!phase_.open()) return;
  auto parsed = protocol::parse_client_message(text, parse_limits(ctx_.limits));
  if (!parsed) return refuse(parsed.error());
  const auto& msg = *parsed;
  const MessageKind kind = kind_of(msg);
  if (auto refusal = phase_.refusal(kind)) return refuse(*refusal);
  if (auto input = input_kind(kind); input && !admit(*input)) return;
  if (auto* hello = std::get_if<protocol::Hello>(&msg)) return handle_hello(*hello);
  if (auto* join = std::get_if<protocol::Join>(&msg)) return handle_join(join->room);
  if (auto* set = std::get_if<protocol::SetAvatar>(&msg)) return handle_set_avatar(set->avatar);
  if (auto* cal = std::get_if<protocol::Calibrate>(&msg)) return handle_calibrate(cal->height, cal->arm_span);
  if (auto* ping = std::get_if<protocol::Ping>(&msg))
    return send(std::make_shared<const std::string>(protocol::to_json(protocol::Pong{ping->t, unix_seconds() * 1000.0})));
  // bye
  close_with(kCloseNormal, "bye");
}

void ClientSession::on_binary(std::span<const uint8_t> frame) {
  if (!phase_.open()) return;
  if (auto refusal = phase_.refusal(MessageKind::pose)) return refuse(*refusal);
  if (protocol::frame_kind(frame) == static_cast<uint8_t>(protocol::FrameKind::voice)) {
    if (wants_voice_) return handle_voice(frame);
    return refuse(make_error(protocol_error::bad_frame_kind, "voice.kind: 3 needs the \"voice\" feature"));
  }
  handle_pose(frame);
}

void ClientSession::on_oversized(size_t bytes) {
  if (!phase_.open()) return;
  refuse(make_error(protocol_error::frame_too_large, "message of " + std::to_string(bytes) + " bytes; the limit is " +
                                                         std::to_string(ctx_.limits.max_frame_bytes)));
}

void ClientSession::on_timer(Clock::time_point now) {
  if (!phase_.open()) return;
  if (!phase_.identified() && now - opened_at_ > std::chrono::milliseconds(ctx_.limits.hello_timeout_ms))
    return refuse(make_error(protocol_error::hello_timeout,
                             "no hello within " + std::to_string(ctx_.limits.hello_timeout_ms) + " ms"));
  // A token is checked at hello and for as long as the session lasts (PROTOCOL.md: token_expired).
  if (claims_ && claims_->expires > 0 && unix_seconds() >= static_cast<double>(claims_->expires))
    refuse(make_error(protocol_error::token_expired, "the session's token has expired"));
}

void ClientSession::on_transport_closed() {
  leave_room();
  phase_.apply(PhaseEvent::transport_closed);
  alive_.store(false, std::memory_order_release);
  ctx_.sessions.remove(this);
}

void ClientSession::shut_down() {
  net::post(strand_, [self = shared_from_this()] {
    if (self->phase_.open()) self->refuse(make_error(protocol_error::server_shutdown, "the server is shutting down"));
  });
}

// --- Messages ----------------------------------------------------------------------------------

bool ClientSession::admit(InputKind kind) {
  switch (policy_.admit(kind, now_seconds())) {
    case Admission::accept:
      return true;
    case Admission::drop:
      return false;
    case Admission::drop_and_tell:
      if (kind == InputKind::pose)
        refuse(make_error(protocol_error::pose_rate, "pose frames arrive faster than " +
                                                         std::to_string(static_cast<int>(ctx_.limits.max_pose_rate)) +
                                                         " per second; extra frames are dropped"));
      else if (kind == InputKind::voice)
        refuse(make_error(protocol_error::voice_rate, "voice frames arrive faster than " +
                                                          std::to_string(static_cast<int>(ctx_.limits.max_voice_rate)) +
                                                          " per second; extra frames are dropped"));
      else
        refuse(make_error(protocol_error::rate_limited,
                          std::string(input_kind_name(kind)) + ": more than " +
                              std::to_string(static_cast<int>(policy_.bucket(kind).rate())) +
                              " per second; extra messages are dropped"));
      return false;
    case Admission::close_flooding: {
      protocol::ErrorMessage msg = protocol::to_message(make_error(
          protocol_error::rate_limited, "more than " + std::to_string(InputPolicy::kMaxDropsPerSecond) +
                                            " messages over their rate limits in a second: closing"));
      msg.fatal = true;
      ctx_.metrics.count_error(std::string(protocol::wire_code(protocol_error::rate_limited)));
      send(std::make_shared<const std::string>(protocol::to_json(msg)));
      close_with(kClosePolicy, "rate_limited");
      return false;
    }
  }
  return false;
}

// 1. The token (with --auth-secret), 2. the avatar, fetched from the cluster's store only for a
// hello whose token verified (and checked again when the fetch answers: it may have expired),
// 3. who this is, 4. the room.
void ClientSession::handle_hello(const protocol::Hello& hello, bool after_fetch) {
  ++fetch_generation_;  // a fetch for an earlier message is answered to nobody
  // 1. The token.
  std::string name = hello.name;
  std::optional<TokenClaims> claims;
  if (!ctx_.auth_secret.empty()) {
    if (!hello.token || hello.token->empty())
      return refuse(make_error(protocol_error::token_missing, "hello.token: this server requires a token"));
    auto verified = verify_token(*hello.token, ctx_.auth_secret, static_cast<int64_t>(unix_seconds()));
    if (!verified) return refuse(verified.error());
    if (!verified->allows(hello.room))
      return refuse(make_error(protocol_error::room_forbidden, "hello.room: the token does not grant that room"));
    claims = std::move(*verified);
    name = claims->subject;  // the token, not the client, says who this is
  }
  // 2. The avatar.
  const Avatar* avatar = ctx_.avatars.find(hello.avatar);
  if (!avatar) {
    if (!after_fetch && can_fetch(hello.avatar))
      return fetch_then(hello.avatar, [hello](ClientSession& self) {
        if (self.phase_.phase() == Phase::connected) self.handle_hello(hello, true);
      });
    if (!hello.avatar.empty())
      return refuse(make_error(protocol_error::unknown_avatar, "hello.avatar: not in /api/avatars"));
    avatar = ctx_.avatars.fallback();
    if (!avatar) return refuse(make_error(protocol_error::internal, "this server has no avatars"));
  }
  // 3. Who this is.
  if (!wear(avatar)) return refuse(make_error(protocol_error::unknown_avatar, "hello.avatar: not in /api/avatars"));
  claims_ = std::move(claims);
  user_id_ = ctx_.next_user_id.fetch_add(1);
  name_ = std::move(name);
  calibration_ = Calibration{};
  if (hello.height) calibration_.height = static_cast<float>(*hello.height);
  told_height_ = hello.height.has_value();
  told_arm_span_ = false;
  // Features belong to the session; this server knows "hands" and "voice" (others are ignored).
  const auto asked = [&](std::string_view feature) {
    return std::find(hello.features.begin(), hello.features.end(), feature) != hello.features.end();
  };
  wants_hands_ = asked(protocol::kFeatureHands);
  wants_voice_ = asked(protocol::kFeatureVoice);
  may_speak_ = !claims_ || claims_->speak;
  voice_listener_.store(wants_voice_ ? user_id_ : 0, std::memory_order_relaxed);
  phase_.apply(PhaseEvent::hello_accepted);
  // 4. The room.
  resolve_room(hello.room);
}

void ClientSession::handle_join(const std::string& room) {
  if (phase_.phase() == Phase::in_room && room_ && room_->name() == room)
    return refuse(make_error(protocol_error::already_joined, "join.room: already in that room"));
  if (claims_ && !claims_->allows(room))
    return refuse(make_error(protocol_error::room_forbidden, "join.room: the token does not grant that room"));
  leave_room();
  phase_.apply(PhaseEvent::join_requested);
  resolve_room(room);
}

void ClientSession::handle_set_avatar(const std::string& avatar_id, bool after_fetch) {
  ++fetch_generation_;
  const Avatar* avatar = ctx_.avatars.find(avatar_id);
  if (!avatar && !after_fetch && can_fetch(avatar_id))
    return fetch_then(avatar_id, [avatar_id](ClientSession& self) {
      const Phase p = self.phase_.phase();
      if (p != Phase::closing && p != Phase::closed) self.handle_set_avatar(avatar_id, true);
    });
  if (!avatar || !wear(avatar)) return refuse(make_error(protocol_error::unknown_avatar, "set_avatar.avatar: not in /api/avatars"));
  if (user_) user_->avatar.store(avatar, std::memory_order_release);
  if (phase_.phase() == Phase::in_room) room_->announce_avatar(user_id_, avatar->id);
}

bool ClientSession::can_fetch(const std::string& avatar_id) const {
  return ctx_.uploads && ctx_.uploads->shares() && !avatar_id.empty() && !fetch_under_way_ &&
         fetches_started_ < kMaxAvatarFetches;
}

void ClientSession::fetch_then(const std::string& avatar_id, std::function<void(ClientSession&)> then) {
  const uint64_t generation = fetch_generation_;
  ++fetches_started_;
  fetch_under_way_ = true;
  ctx_.metrics.avatar_fetches.fetch_add(1, std::memory_order_relaxed);
  std::weak_ptr<ClientSession> weak = weak_from_this();
  ctx_.uploads->fetch(avatar_id, [weak, generation, strand = strand_, then = std::move(then)](bool) mutable {
    net::post(strand, [weak, generation, then = std::move(then)] {
      auto self = weak.lock();
      if (!self) return;
      self->fetch_under_way_ = false;
      if (self->fetch_generation_ == generation) then(*self);
    });
  });
}

void ClientSession::handle_calibrate(double height, std::optional<double> arm_span) {
  calibration_.height = static_cast<float>(height);
  calibration_.arm_span = arm_span ? static_cast<float>(*arm_span) : 0.0f;
  told_height_ = true;
  told_arm_span_ = arm_span.has_value();
  if (!user_) return;
  user_->requested_arm_span.store(calibration_.arm_span);
  user_->requested_height.store(calibration_.height, std::memory_order_release);
}

void ClientSession::handle_pose(std::span<const uint8_t> frame) {
  protocol::PoseLimits limits;
  limits.max_radius = ctx_.limits.max_tracking_radius_m;
  auto decoded = protocol::decode_pose(frame, limits);
  if (!decoded) return refuse(decoded.error());
  if (!admit(InputKind::pose)) return;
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
    refuse(make_error(protocol_error::pose_invalid, "pose." + std::string(part_name(part)) + ": " +
                                                        std::string(reject_name(why)) + "; that pose is ignored"));
  in.tracked_flags = (in.frame.head.valid ? 1 : 0) | (in.frame.left.valid ? 2 : 0) | (in.frame.right.valid ? 4 : 0);
  // Any session may send a hands block (decode_pose has checked it); a frame without one relays
  // no fingers, and the snapshot derives both hands from the buttons.
  in.hands = p.hands.value_or(protocol::HandsBlock{});
  if (user_) user_->pose.publish(in);  // none while the room is being looked up: dropped
}

// A voice frame (PROTOCOL.md 4.5): checked, then queued for the room's next tick, which relays it
// to the others. Its Opus packet is never decoded here.
void ClientSession::handle_voice(std::span<const uint8_t> frame) {
  auto& m = ctx_.metrics;
  auto decoded = protocol::decode_voice(frame);
  // A dropped frame counts once, and its packet's bytes (an invalid frame's: all of them).
  const auto drop = [&](std::atomic<uint64_t>& reason) {
    m.voice_dropped_bytes.fetch_add(decoded ? decoded->payload.size() : frame.size(), std::memory_order_relaxed);
    reason.fetch_add(1, std::memory_order_relaxed);
  };
  if (!decoded) {
    drop(m.voice_dropped_invalid);
    return refuse(decoded.error());
  }
  if (!may_speak_) {
    drop(m.voice_dropped_forbidden);
    const double now = now_seconds();
    if (now - voice_forbidden_told_at_ < 1.0) return;
    voice_forbidden_told_at_ = now;
    return refuse(make_error(protocol_error::voice_forbidden,
                             "voice: this session's token does not allow speaking; its voice is not relayed"));
  }
  if (!admit(InputKind::voice)) return drop(m.voice_dropped_rate);
  if (phase_.phase() != Phase::in_room || !user_) return drop(m.voice_dropped_no_room);
  if (!user_->voice.push(*decoded)) return drop(m.voice_dropped_queue_full);
  m.voice_received.fetch_add(1, std::memory_order_relaxed);
}

// --- Rooms -------------------------------------------------------------------------------------

void ClientSession::resolve_room(const std::string& room_name) {
  if (!ctx_.cluster || ctx_.rooms.hosts(room_name)) return join_local(room_name);
  // Ask the directory who owns the room (off this strand: Redis is never waited on here). The
  // answer comes back as a post; a stale one (the session moved on or closed) is dropped there.
  const uint64_t generation = ++lookup_generation_;
  std::weak_ptr<ClientSession> weak = weak_from_this();
  ctx_.cluster->claim(room_name, [weak, room_name, generation, strand = strand_](Claim claim) {
    net::post(strand, [weak, room_name, generation, claim = std::move(claim)] {
      if (auto self = weak.lock()) self->on_claim(room_name, generation, claim);
    });
  });
}

void ClientSession::on_claim(const std::string& room_name, uint64_t generation, const Claim& claim) {
  const bool current = phase_.phase() == Phase::hello && generation == lookup_generation_;
  if (!current) {
    // Claimed for a session that is gone or elsewhere by now: give the claim back unless a room
    // here uses it.
    if (claim.outcome != ClaimOutcome::elsewhere && claim.outcome != ClaimOutcome::busy)
      ctx_.cluster->release_if_unhosted(room_name);
    return;
  }
  switch (claim.outcome) {
    case ClaimOutcome::elsewhere:
      return redirect(claim.url);
    case ClaimOutcome::busy:
      return refuse(make_error(protocol_error::server_busy, "the room directory is overloaded; try again later"));
    case ClaimOutcome::owned:
    case ClaimOutcome::degraded:
      return join_local(room_name);
  }
}

void ClientSession::join_local(const std::string& room_name) {
  // A new room takes a token of this address group's bucket (asked only when the room would be
  // created, under the manager's lock); a room that exists is joined without one.
  RateTable::Verdict creation = RateTable::Verdict::taken;
  const auto may_create = [&] {
    if (ctx_.room_creations) creation = ctx_.room_creations->take(peer_, now_seconds());
    return creation == RateTable::Verdict::taken;
  };
  auto room = ctx_.rooms.get_or_create(room_name, may_create);
  if (!room && creation != RateTable::Verdict::taken)
    return refuse_resolution(
        make_error(protocol_error::room_creation_rate,
                   creation == RateTable::Verdict::empty
                       ? "this address (" + peer_.to_string() + ") created its maximum of " +
                             std::to_string(static_cast<int>(ctx_.room_creations->burst())) +
                             " rooms a minute (max-rooms-per-minute); join a room that exists or wait a little"
                       : "too many addresses are creating rooms at once; join a room that exists or wait a little"),
        room_name);
  if (!room)
    return refuse_resolution(make_error(protocol_error::too_many_rooms,
                                        "this server has its maximum of " + std::to_string(ctx_.limits.max_rooms) + " rooms"),
                             room_name);
  // A fresh record for this visit: the room being left may still tick the old one.
  user_ = std::make_shared<User>();
  user_->id = user_id_;
  user_->name = name_;
  user_->wants_hands = wants_hands_;
  user_->wants_voice = wants_voice_;
  user_->avatar.store(avatar_, std::memory_order_release);
  user_->calibration = calibration_;
  user_->told_height = told_height_;
  user_->told_arm_span = told_arm_span_;
  // What an earlier room measured of a user that never said it: the next room starts from it (no
  // 2 s at the default height after every join) and measures only a wider T.
  if (!told_height_ && measured_height_ > 0.0f) {
    user_->calibration.height = measured_height_;
    user_->measured_height_taken = true;
    user_->measured_height.store(measured_height_, std::memory_order_relaxed);
  }
  if (!told_arm_span_ && measured_arm_span_ > 0.0f) {
    user_->calibration.arm_span = measured_arm_span_;
    user_->measured_arm_span.store(measured_arm_span_, std::memory_order_relaxed);
  }
  room_ = room;
  phase_.apply(PhaseEvent::room_resolved);
  room->request_join(shared_from_this(), user_, ++join_ticket_);
}

void ClientSession::refuse_resolution(const protocol::Error& error, const std::string& room_name) {
  phase_.apply(PhaseEvent::join_refused);
  if (phase_.phase() == Phase::connected) opened_at_ = Clock::now();  // a fresh hello deadline for the corrected hello
  if (ctx_.cluster) ctx_.cluster->release_if_unhosted(room_name);
  refuse(error);
}

void ClientSession::keep_measured_calibration(const User& user) {
  if (const float h = user.measured_height.load(std::memory_order_relaxed); h > 0.0f) measured_height_ = h;
  if (const float a = user.measured_arm_span.load(std::memory_order_relaxed); a > 0.0f) measured_arm_span_ = a;
}

void ClientSession::leave_room() {
  // Exactly one leave for every request_join, to the same room: the room ignores a leave for a
  // join it refused.
  if (room_ && user_) room_->leave(user_id_);
  if (user_) keep_measured_calibration(*user_);
  room_.reset();
  user_.reset();
}

void ClientSession::redirect(const std::string& url) {
  ctx_.metrics.redirects.fetch_add(1, std::memory_order_relaxed);
  send(std::make_shared<const std::string>(protocol::to_json(protocol::Redirect{url})));
  close_with(kCloseNormal, "redirect");
}

void ClientSession::post_text(uint64_t from, std::shared_ptr<const std::string> text) {
  net::post(strand_, [self = shared_from_this(), from, text = std::move(text)]() mutable {
    // A room's texts reach only its members: not a session that left it (or has not joined yet).
    if (self->phase_.phase() == Phase::in_room && self->room_ && self->room_->serial() == from) self->send(std::move(text));
  });
}

SnapshotRef ClientSession::take_snapshot() {
  SnapshotRef s = snapshot_.take();
  if (s && (phase_.phase() != Phase::in_room || !room_ || s.origin() != room_->serial())) s.reset();  // a room it left
  return s;
}

SnapshotParts ClientSession::parts_of(const SnapshotRef& snapshot) const {
  return snapshot_parts(snapshot.buffer(), user_id_, wants_voice_);
}

void ClientSession::offer_snapshot(SnapshotRef snapshot) {
  // Latest wins: a snapshot not yet written is replaced, never queued behind; the voice records
  // it held for this listener are lost with it (counted).
  if (SnapshotRef old = snapshot_.offer(std::move(snapshot))) {
    ctx_.metrics.snapshots_replaced.fetch_add(1, std::memory_order_relaxed);
    if (const uint32_t listener = voice_listener_.load(std::memory_order_relaxed)) {
      const OthersVoice lost = others_voice(old.buffer(), listener);
      if (lost.records) {
        ctx_.metrics.voice_dropped_replaced.fetch_add(lost.records, std::memory_order_relaxed);
        ctx_.metrics.voice_dropped_bytes.fetch_add(lost.bytes, std::memory_order_relaxed);
      }
    }
  }
  if (!wake_posted_.exchange(true, std::memory_order_acq_rel))
    net::post(strand_, [self = shared_from_this()] {
      self->wake_posted_.store(false, std::memory_order_release);
      if (auto t = self->transport_.lock(); t && self->phase_.phase() == Phase::in_room) t->wake();
    });
}

void ClientSession::post_joined(std::shared_ptr<Room> room, uint64_t ticket, std::string welcome) {
  net::post(strand_, [self = shared_from_this(), room = std::move(room), ticket, welcome = std::move(welcome)]() mutable {
    // A late answer (the session moved on or is closing) is dropped: its leave is already posted.
    if (self->phase_.phase() != Phase::joining || ticket != self->join_ticket_ || room != self->room_) return;
    self->phase_.apply(PhaseEvent::joined);
    self->send(std::make_shared<const std::string>(std::move(welcome)));
  });
}

void ClientSession::post_join_refused(uint64_t ticket, protocol::Error error) {
  net::post(strand_, [self = shared_from_this(), ticket, error = std::move(error)] {
    if (self->phase_.phase() != Phase::joining || ticket != self->join_ticket_) return;
    self->room_.reset();
    self->user_.reset();
    self->phase_.apply(PhaseEvent::join_refused);
    if (self->phase_.phase() == Phase::connected) self->opened_at_ = Clock::now();  // a fresh hello deadline
    self->refuse(error);
  });
}

void ClientSession::post_redirect(uint64_t from, std::string url) {
  net::post(strand_, [self = shared_from_this(), from, url = std::move(url)] {
    const Phase p = self->phase_.phase();
    if ((p != Phase::joining && p != Phase::in_room) || !self->room_ || self->room_->serial() != from) return;
    self->leave_room();
    self->redirect(url);
  });
}

// --- Output ------------------------------------------------------------------------------------

void ClientSession::send(std::shared_ptr<const std::string> text) {
  if (auto t = transport_.lock()) t->send_text(std::move(text));
}

void ClientSession::refuse(const protocol::Error& error) {
  ctx_.metrics.count_error(std::string(protocol::wire_code(error.code)));
  protocol::ErrorMessage msg = protocol::to_message(error);
  uint16_t close = error.fatal() ? error.close_code() : 0;
  if (!close && policy_.over_error_budget(now_seconds())) {
    msg.fatal = true;
    msg.message += " (more than " + std::to_string(InputPolicy::kMaxErrorsPerSecond) + " errors in a second: closing)";
    close = kClosePolicy;
  }
  send(std::make_shared<const std::string>(protocol::to_json(msg)));
  if (close) close_with(close, std::string(protocol::wire_code(error.code)));
}

void ClientSession::close_with(uint16_t code, std::string reason) {
  if (!phase_.open()) return;
  leave_room();
  phase_.apply(PhaseEvent::close_decided);
  alive_.store(false, std::memory_order_release);
  if (auto t = transport_.lock()) t->close(code, std::move(reason));
}

}  // namespace embody::server
