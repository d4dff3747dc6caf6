#include "chaos_actor_base.hpp"

#include <algorithm>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/this_coro.hpp>

#include <embody/protocol/message_json.hpp>
#include <embody/protocol/message_parse.hpp>
#include <embody/protocol/voice_frame.hpp>

namespace embody::sim::chaos {

namespace {

bool observer(ActorKind k) { return k == ActorKind::well_behaved || k == ActorKind::room_changer; }

std::string error_text(const std::string& code, const std::string& message, bool fatal) {
  return "error " + code + (fatal ? " (fatal)" : "") + ": " + message;
}

// An observer's snapshot: decoded in full with the protocol library; its ids go to the Book.
void on_snapshot(ActorEnv& env, Session& s, std::span<const uint8_t> bytes) {
  env.book.count(Op::snapshot);
  if (!observer(s.kind)) return;
  auto r = protocol::decode_snapshot(bytes, s.scratch);
  if (!r) {
    env.book.finding("snapshot_decode", s.who() + ": snapshot does not decode: " + r.error().message);
    return;
  }
  env.book.count(Op::snapshot_decoded);
  // Voice (PROTOCOL.md 4.5): never the listener's own, and only of users of the same tick's
  // room: the records come from the users the tick solved, each of whom has an entry.
  for (const auto& r : s.scratch.voice) {
    env.book.count(Op::voice_heard);
    if (r.speaker == s.id && s.id != 0)
      env.book.finding("own_voice", s.who() + ": a snapshot carries its own voice (seq " + std::to_string(r.seq) + ")");
    const bool member = std::any_of(s.scratch.entries.begin(), s.scratch.entries.end(),
                                    [&](const protocol::SnapshotEntry& e) { return e.id == r.speaker; });
    if (!member)
      env.book.finding("voice_from_outside", s.who() + ": voice of user " + std::to_string(r.speaker) +
                                                 ", who has no entry in that snapshot");
  }
  if (s.welcomes == 0 || s.join_pending) return;  // the old room's, or before any room
  std::vector<uint32_t> ids;
  ids.reserve(s.scratch.entries.size());
  for (const auto& e : s.scratch.entries) ids.push_back(e.id);
  env.book.set_snapshot(s.actor, std::move(ids));
}

void on_error(ActorEnv& env, Session& s, const protocol::ErrorMessage& e) {
  ++s.errors;
  if (e.code == "rate_limited") env.book.count(Op::rate_limited);
  if (e.code == "pose_rate") env.book.count(Op::pose_rate);
  if (e.code == "stalled") env.book.count(Op::stalled_closed);
  if (s.we_close && e.code == "server_shutdown") return;
  if (!error_allowed(s.kind, e.code))
    env.book.finding(observer(s.kind) ? "well_behaved_error" : "unexpected_error",
                     s.who() + ": " + error_text(e.code, e.message, e.fatal));
  if (s.join_pending && !e.fatal) {
    // A refused join: the session is in no room now (PROTOCOL.md 2.3).
    s.join_pending = false;
    s.room.clear();
    env.book.set_room(s.actor, "", s.id);
  }
}

void on_welcome(ActorEnv& env, Session& s, const protocol::Welcome& w) {
  ++s.welcomes;
  env.book.count(Op::welcome);
  s.id = w.id;
  s.room = w.room;
  s.join_pending = false;
  s.peers = {w.id};
  for (const auto& p : w.peers) s.peers.insert(p.id);
  env.book.set_room(s.actor, w.room, w.id);
  env.book.set_peers(s.actor, s.peers);
}

void on_text(ActorEnv& env, Session& s, std::span<const uint8_t> bytes) {
  env.book.count(Op::text_in);
  auto msg = protocol::parse_server_message({reinterpret_cast<const char*>(bytes.data()), bytes.size()});
  if (!msg) {
    env.book.finding("server_message", s.who() + ": a server message does not parse: " + msg.error().message);
    return;
  }
  if (auto* w = std::get_if<protocol::Welcome>(&*msg)) {
    on_welcome(env, s, *w);
  } else if (auto* j = std::get_if<protocol::PeerJoined>(&*msg)) {
    env.book.count(Op::peer_event);
    s.peers.insert(j->peer.id);
    if (observer(s.kind)) env.book.set_peers(s.actor, s.peers);
  } else if (auto* l = std::get_if<protocol::PeerLeft>(&*msg)) {
    env.book.count(Op::peer_event);
    s.peers.erase(l->id);
    if (observer(s.kind)) env.book.set_peers(s.actor, s.peers);
  } else if (std::holds_alternative<protocol::PeerAvatar>(*msg)) {
    env.book.count(Op::peer_event);
  } else if (auto* e = std::get_if<protocol::ErrorMessage>(&*msg)) {
    on_error(env, s, *e);
  } else if (std::holds_alternative<protocol::Pong>(*msg)) {
    ++s.pongs;
    env.book.count(Op::pong);
  } else if (auto* r = std::get_if<protocol::Redirect>(&*msg)) {
    env.book.count(Op::redirect);  // fine in a cluster: the actor follows it
    s.redirect = r->url;
  }
}

// The stream ended: judge how, unless we ended it.
void on_end(ActorEnv& env, Session& s) {
  s.ended = true;
  env.book.set_open(s.actor, false, s.url.text());
  if (s.we_close) return;
  const uint16_t code = s.link.close_code();
  if (code) env.book.count(code == 1008 ? Op::policy_closed : Op::server_closed);
  if (!s.redirect.empty()) return;
  if (code ? !close_allowed(s.kind, code) : observer(s.kind)) {
    const std::string how = code ? "close " + std::to_string(code) + " " + s.link.close_reason()
                                 : "no close frame: " + s.link.error().message();
    env.book.finding(observer(s.kind) ? "well_behaved_closed" : "unexpected_close", s.who() + ": closed by the server, " + how);
  }
}

}  // namespace

net::awaitable<void> sleep_for(double seconds) {
  net::steady_timer t(co_await net::this_coro::executor);
  t.expires_after(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)));
  (void)co_await t.async_wait(kTuple);
}

bool running(const Book& book) { return book.phase() == Phase::running; }

net::awaitable<bool> hold_if_paused(Book& book, size_t actor) {
  if (book.phase() == Phase::pausing) {
    book.set_quiescent(actor, true);
    while (book.phase() == Phase::pausing) co_await sleep_for(0.05);
    book.set_quiescent(actor, false);
  }
  co_return book.phase() != Phase::stopping;
}

std::string hello_json(size_t actor, const std::string& room, const std::string& avatar) {
  protocol::Hello h;
  h.name = "chaos-" + std::to_string(actor);
  h.room = room;
  h.avatar = avatar;
  h.features = {std::string(protocol::kFeatureVoice)};  // everyone hears; observers also talk
  return protocol::to_json(h);
}

std::vector<uint8_t> voice_bytes(const ActorEnv& env, Session& s, size_t size) {
  std::vector<uint8_t> packet(size);
  for (size_t i = 0; i < size; ++i) packet[i] = static_cast<uint8_t>(s.actor * 7 + s.voice_seq + i);
  const uint16_t seq = s.voice_seq++;
  return protocol::encode_voice({0, seq, static_cast<uint32_t>(env.book.now_s() * 1000), packet});
}

std::array<uint8_t, protocol::kPoseFrameSize> pose_bytes(const ActorEnv& env, Session& s) {
  protocol::PoseFrame pose;
  env.motion.sample(env.book.now_s(), s.actor, pose);
  pose.seq = s.seq++;
  pose.client_time_ms = static_cast<uint32_t>(env.book.now_s() * 1000);
  return protocol::encode_pose(pose);
}

bool error_allowed(ActorKind kind, const std::string& code) {
  if (code == "internal") return false;
  switch (kind) {
    case ActorKind::well_behaved:
    case ActorKind::room_changer: return false;
    case ActorKind::avatar_flooder:
    case ActorKind::ping_flooder:
    case ActorKind::pose_flooder: return code == "rate_limited" || code == "pose_rate";
    case ActorKind::staller: return code == "stalled" || code == "rate_limited";  // its ping burst
    case ActorKind::abrupt:
    case ActorKind::malformed: return true;  // they provoke them; only `internal` is wrong
  }
  return false;
}

bool close_allowed(ActorKind kind, uint16_t close) {
  if (close == 1011) return false;
  switch (kind) {
    case ActorKind::well_behaved:
    case ActorKind::room_changer: return false;  // only after our own bye, not judged here
    case ActorKind::avatar_flooder:
    case ActorKind::ping_flooder:
    case ActorKind::pose_flooder: return close == 1008;
    case ActorKind::staller: return close == 4408 || close == 1008;
    case ActorKind::abrupt:
    case ActorKind::malformed: return true;
  }
  return false;
}

net::awaitable<void> read_session(ActorEnv& env, SessionPtr s) {
  s->reader_running = true;
  while (co_await s->link.read()) {
    const auto bytes = s->link.message();
    if (s->link.got_text()) on_text(env, *s, bytes);
    else on_snapshot(env, *s, bytes);
    if (s->stop_after_welcome && s->welcomes > 0) {
      s->reader_running = false;  // the staller stops reading here
      co_return;
    }
  }
  s->reader_running = false;
  on_end(env, *s);
}

void start_reader(ActorEnv& env, const SessionPtr& s) {
  if (s->reader_running || s->ended) return;
  s->reader_running = true;  // before the coroutine's first step: no second reader meanwhile
  net::co_spawn(s->link.socket().get_executor(), read_session(env, s), net::detached);
}

}  // namespace embody::sim::chaos
