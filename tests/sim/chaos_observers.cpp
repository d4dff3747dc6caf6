// The well-behaved actors: well_behaved (hello, poses at 72 Hz, a ping every 2 s, reads and
// decodes everything) and room_changer (the same, and a join to another room every few seconds).
// They are the observers the checkpoints compare: the server must never refuse or close them.
#include <boost/asio/co_spawn.hpp>

#include "chaos_actor_base.hpp"
#include <embody/protocol/message_json.hpp>

namespace embody::sim::chaos {

namespace {

constexpr double kPoseHz = 72.0;
constexpr double kVoiceHz = 50.0;  // one 20 ms packet each (PROTOCOL.md 4.5), under the 60/s limit
constexpr double kPingEvery = 2.0;
constexpr int kMaxReconnects = 20;

struct Drive {
  double next_pose, next_ping, next_join, next_voice;
};

// One step of a room changer: a join to another room (never while paused, never two at once).
net::awaitable<void> maybe_join(ActorEnv& env, const SessionPtr& s, ChaosRng& rng, Drive& d, double now) {
  if (s->kind != ActorKind::room_changer || !running(env.book) || s->join_pending || now < d.next_join) co_return;
  d.next_join = now + rng.uniform(1.5, 4.0);  // under the join bucket (1/s, burst 3)
  size_t current = 0;
  const size_t all = env.options.rooms + kTransientRooms;
  for (size_t i = 0; i < all; ++i)
    if (room_name(i, env.options.rooms) == s->room) current = i;
  const std::string next = room_name(pick_other_room(rng, current, env.options.rooms), env.options.rooms);
  env.book.touch_room(s->room);
  env.book.touch_room(next);
  s->join_pending = true;
  env.book.set_room(s->actor, "", s->id);  // in between: in no room as far as the checks go
  s->peers.clear();  // before the send: the welcome may be read while it is written
  env.book.count(Op::join);
  const std::string join = protocol::to_json(protocol::Join{next});
  (void)co_await s->link.send_text(join);
}

// Poses, pings and joins until the run stops, the stream ends or a redirect comes.
net::awaitable<void> drive(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  const double start = env.book.now_s();
  Drive d{start, start + kPingEvery, start + rng.uniform(1.0, 3.0), start + rng.uniform(0.0, 0.02)};
  // Half the observers talk the whole run (the others listen): the voice path under chaos.
  const bool talks = s->actor % 2 == 0;
  double join_sent = 0;
  while (env.book.phase() != Phase::stopping && !s->ended && s->redirect.empty()) {
    const double now = env.book.now_s();
    // Quiescent only in a settled state: welcomed, no join in flight.
    env.book.set_quiescent(s->actor, env.book.phase() == Phase::pausing && !s->join_pending);
    if (s->join_pending && now - join_sent > 5.0 && join_sent > 0) {
      env.book.finding("well_behaved_error", s->who() + ": no welcome within 5 s of a join");
      s->join_pending = false;
    }
    if (now >= d.next_pose) {
      if (!s->join_pending && !s->room.empty()) {
        const auto frame = pose_bytes(env, *s);
        if (co_await s->link.send_binary(frame)) env.book.count(Op::pose);
      }
      d.next_pose += 1.0 / kPoseHz;
      if (d.next_pose < now) d.next_pose = now + 1.0 / kPoseHz;  // skip missed deadlines, no burst
    }
    if (talks && now >= d.next_voice) {
      if (!s->join_pending && !s->room.empty()) {
        const auto frame = voice_bytes(env, *s);
        if (co_await s->link.send_binary(frame)) env.book.count(Op::voice);
      }
      d.next_voice += 1.0 / kVoiceHz;
      if (d.next_voice < now) d.next_voice = now + 1.0 / kVoiceHz;
    }
    if (now >= d.next_ping) {
      env.book.count(Op::ping);
      const std::string ping = protocol::to_json(protocol::Ping{now * 1000});
      (void)co_await s->link.send_text(ping);
      d.next_ping += kPingEvery;
    }
    const bool was_pending = s->join_pending;
    co_await maybe_join(env, s, rng, d, now);
    if (!was_pending && s->join_pending) join_sent = now;
    const double wake = std::min({d.next_pose, d.next_ping, talks ? d.next_voice : d.next_pose, now + 0.05});
    co_await sleep_for(std::max(0.0, wake - env.book.now_s()));
  }
  env.book.set_quiescent(s->actor, false);
}

net::awaitable<void> run_observer(ActorEnv& env, size_t actor, ActorKind kind) {
  auto rng = ChaosRng::for_actor(env.options.seed, actor);
  co_await sleep_for(rng.uniform(0, 0.5));  // not all at once
  WsUrl url = env.options.url;
  std::string room = room_name(pick_room(rng, env.options.rooms, false), env.options.rooms);
  for (int attempt = 0; attempt <= kMaxReconnects && env.book.phase() != Phase::stopping; ++attempt) {
    auto s = std::make_shared<Session>(co_await net::this_coro::executor, actor, kind);
    s->url = url;
    if (!co_await open_session(env, s, room, 0, true) || s->ended) {
      env.book.set_open(actor, false, url.text());
      co_await sleep_for(1.0);
      continue;
    }
    co_await drive(env, s, rng);
    if (!s->redirect.empty()) {
      std::string error;
      auto next = parse_ws_url(s->redirect, error);
      co_await leave(env, s, CloseStyle::close_frame);
      if (!next) env.book.finding("bad_redirect", s->who() + ": " + error);
      else url = *next;
      continue;
    }
    if (!s->ended) {
      co_await leave(env, s, CloseStyle::bye);
      break;  // stopping
    }
    co_await sleep_for(1.0);  // closed by the server (a finding already): try again
    if (!s->room.empty()) room = s->room;
  }
  env.book.set_done(actor);
}

}  // namespace

net::awaitable<void> run_rogue(ActorEnv& env, size_t actor, ActorKind kind);  // chaos_rogues.cpp

void spawn_actors(net::io_context& ioc, ActorEnv& env) {
  const auto& kinds = env.book.kinds();
  for (size_t i = 0; i < kinds.size(); ++i) {
    const bool obs = kinds[i] == ActorKind::well_behaved || kinds[i] == ActorKind::room_changer;
    auto done = [&env, i](std::exception_ptr e) {
      if (!e) return;
      try {
        std::rethrow_exception(e);
      } catch (const std::exception& x) {
        env.book.finding("tool", "actor " + std::to_string(i) + ": escaped: " + x.what());
      }
      env.book.set_done(i);
    };
    net::co_spawn(ioc, obs ? run_observer(env, i, kinds[i]) : run_rogue(env, i, kinds[i]), done);
  }
}

}  // namespace embody::sim::chaos
