// The flooders and the stallers: episodes of connect, hello, trouble, leave, again until the run
// stops. Flooders send set_avatar, ping or pose frames far above their limits while reading
// everything (they may get rate_limited / pose_rate and a 1008 close); stallers stop reading
// with a small receive buffer and later leave one way or another, or wait to be closed
// (`stalled`, 4408).
#include "chaos_actor_base.hpp"
#include <embody/protocol/message_json.hpp>

namespace embody::sim::chaos {

namespace {

constexpr int kStallerReceiveBuffer = 4096;

// One message of a flood.
net::awaitable<bool> flood_one(ActorEnv& env, const SessionPtr& s, uint64_t n) {
  switch (s->kind) {
    case ActorKind::avatar_flooder: {
      if (env.avatars.empty()) co_return false;
      env.book.count(Op::set_avatar);
      const std::string text = protocol::to_json(protocol::SetAvatar{env.avatars[n % env.avatars.size()]});
      co_return co_await s->link.send_text(text);
    }
    case ActorKind::ping_flooder:
      env.book.count(Op::ping);
    {
      const std::string text = protocol::to_json(protocol::Ping{static_cast<double>(n)});
      co_return co_await s->link.send_text(text);
    }
    default: {
      env.book.count(Op::pose);
      const auto frame = pose_bytes(env, *s);
      co_return co_await s->link.send_binary(frame);
    }
  }
}

net::awaitable<void> flood_episode(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  const std::string room = room_name(pick_room(rng, env.options.rooms, true), env.options.rooms);
  if (!co_await open_session(env, s, room, 0, true)) {
    co_await leave(env, s, CloseStyle::fin);
    co_return;
  }
  // Rates far above the buckets (set_avatar 2/s, ping 10/s, poses 150/s), in 10 ms batches. The
  // set_avatar flood is large enough (up to 1800) to fill a stalled member's queue of control
  // messages (1024 on today's server): every one is a peer_avatar to the whole room.
  const double rate = s->kind == ActorKind::avatar_flooder ? 600 : s->kind == ActorKind::ping_flooder ? 300 : 450;
  const double until = env.book.now_s() + rng.uniform(0.5, 2.5);
  uint64_t sent = 0;
  const double begin = env.book.now_s();
  while (running(env.book) && !s->ended && env.book.now_s() < until) {
    const auto due = static_cast<uint64_t>((env.book.now_s() - begin) * rate);
    while (sent < due && !s->ended)
      if (!co_await flood_one(env, s, sent++)) break;
    co_await sleep_for(0.01);
  }
  // A while of reading only, then out.
  (void)co_await wait_for([&] { return s->ended || !running(env.book); }, rng.uniform(0.3, 1.2));
  co_await leave(env, s, pick_close(rng));
}

net::awaitable<void> ask_without_reading(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  for (int i = 0; i < 600 && running(env.book); ++i) {
    const std::string ping = protocol::to_json(protocol::Ping{static_cast<double>(i)});
    if (!co_await s->link.send_text(ping)) co_return;
    env.book.count(Op::ping);
  }
  co_await sleep_for(1.0);
  if (!running(env.book)) co_return;
  const size_t all = env.options.rooms + kTransientRooms;
  size_t current = 0;
  for (size_t i = 0; i < all; ++i)
    if (room_name(i, env.options.rooms) == s->room) current = i;
  const std::string next = room_name(pick_other_room(rng, current, env.options.rooms), env.options.rooms);
  env.book.touch_room(s->room);
  env.book.touch_room(next);
  const std::string join = protocol::to_json(protocol::Join{next});
  env.book.count(Op::join);
  (void)co_await s->link.send_text(join);
  s->room = next;  // as far as its claim's clock goes; nobody checks a staller's room
}

net::awaitable<void> stall_episode(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  const std::string room = room_name(pick_room(rng, env.options.rooms, true), env.options.rooms);
  s->stop_after_welcome = true;
  if (!co_await open_session(env, s, room, kStallerReceiveBuffer, true)) {
    co_await leave(env, s, CloseStyle::fin);
    co_return;
  }
  s->stop_after_welcome = false;
  env.book.count(Op::stall);
  // Not reading from here on; half of them keep sending poses (20 Hz) while they stall, and some
  // ask without reading: 600 pings, then a join to another room a second later.
  const bool posing = rng.chance(0.5);
  if (rng.chance(0.3)) co_await ask_without_reading(env, s, rng);
  const double until = env.book.now_s() + rng.uniform(1.0, 9.0);
  while (running(env.book) && env.book.now_s() < until) {
    if (posing) {
      const auto frame = pose_bytes(env, *s);
      if (!co_await s->link.send_binary(frame)) break;
      env.book.count(Op::pose);
    }
    co_await sleep_for(0.05);
  }
  if (running(env.book) && rng.chance(0.35)) {
    // Read again: the server has closed it by now (stalled) or it drains and lives on.
    start_reader(env, s);
    (void)co_await wait_for([&] { return s->ended; }, 2.0);
  }
  co_await leave(env, s, pick_close(rng));
}

}  // namespace

net::awaitable<void> abrupt_episode(ActorEnv& env, const SessionPtr& s, ChaosRng& rng);     // chaos_abrupt.cpp
net::awaitable<void> malformed_episode(ActorEnv& env, const SessionPtr& s, ChaosRng& rng);  // chaos_malformed.cpp

net::awaitable<void> run_rogue(ActorEnv& env, size_t actor, ActorKind kind) {
  auto rng = ChaosRng::for_actor(env.options.seed, actor);
  co_await sleep_for(rng.uniform(0, 1.0));
  // Bounded: at most one episode per 50 ms of the run, whatever happens.
  const auto max_episodes = static_cast<uint64_t>(env.options.seconds * 20) + 10;
  for (uint64_t n = 0; n < max_episodes && co_await hold_if_paused(env.book, actor); ++n) {
    auto s = std::make_shared<Session>(co_await net::this_coro::executor, actor, kind);
    s->url = env.options.url;
    env.book.count(Op::episode);
    switch (kind) {
      case ActorKind::staller: co_await stall_episode(env, s, rng); break;
      case ActorKind::abrupt: co_await abrupt_episode(env, s, rng); break;
      case ActorKind::malformed: co_await malformed_episode(env, s, rng); break;
      default: co_await flood_episode(env, s, rng); break;
    }
    env.book.set_open(actor, false, s->url.text());
    if (running(env.book)) co_await sleep_for(rng.uniform(0.1, 1.0));
  }
  env.book.set_done(actor);
}

}  // namespace embody::sim::chaos
