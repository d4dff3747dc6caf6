// The abrupt actors: one short episode each time, a connection that ends where a client should
// not end it: after the TCP connect, in the middle of the HTTP upgrade, right after the upgrade
// or the hello (no wait for the welcome), after the welcome without bye, in the middle of a
// WebSocket frame. Their rooms are mostly the transient ones, so that a room that such a user
// created must go away again (and its claim with it).
#include "chaos_actor_base.hpp"
#include <embody/protocol/message_json.hpp>

namespace embody::sim::chaos {

namespace {

std::span<const uint8_t> bytes_of(const std::string& s) { return {reinterpret_cast<const uint8_t*>(s.data()), s.size()}; }

// A TCP close or a reset (never a clean one: that is what these actors are about).
void drop(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  if (rng.chance(0.5)) {
    env.book.count(Op::fin);
    s->link.close_fin();
  } else {
    env.book.count(Op::rst);
    s->link.close_rst();
  }
}

// Half of a masked text frame (at least its first byte, never all of it), then a drop.
net::awaitable<void> half_frame(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  const std::string ping = protocol::to_json(protocol::Ping{1});
  const auto frame = client_frame(1, bytes_of(ping), static_cast<uint32_t>(rng.next()));
  const auto part = std::span(frame).first(1 + rng.below(frame.size() - 1));
  env.book.count(Op::half_frame);
  (void)co_await s->link.write_raw(part);
  drop(env, s, rng);
}

// Right after the hello, without waiting: any of the ways out, none of them waited for.
net::awaitable<void> quit_unwaited(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  switch (pick_close(rng)) {
    case CloseStyle::bye: {
      env.book.count(Op::bye);
      const std::string bye = protocol::to_json(protocol::Bye{});
      (void)co_await s->link.send_text(bye);
      drop(env, s, rng);
      break;
    }
    case CloseStyle::close_frame: {
      const uint8_t code[2] = {0x03, 0xe8};  // 1000
      env.book.count(Op::close_frame);
      const auto frame = client_frame(8, code, static_cast<uint32_t>(rng.next()));
      (void)co_await s->link.write_raw(frame);
      drop(env, s, rng);
      break;
    }
    default: drop(env, s, rng); break;
  }
}

net::awaitable<void> half_upgrade(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  const std::string req = "GET " + s->url.target + " HTTP/1.1\r\nHost: " + s->url.host + ":" +
                          std::to_string(s->url.port) +
                          "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n";
  env.book.count(Op::half_upgrade);
  const auto part = bytes_of(req).first(1 + rng.below(req.size() - 1));
  (void)co_await s->link.write_raw(part);
  drop(env, s, rng);
}

}  // namespace

net::awaitable<void> abrupt_episode(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  const AbruptStyle style = pick_abrupt(rng);
  const std::string room = room_name(pick_room(rng, env.options.rooms, true), env.options.rooms);
  env.book.touch_room(room);
  if (style == AbruptStyle::tcp_connect_close || style == AbruptStyle::half_http_upgrade) {
    env.book.count(Op::tcp_connect);
    if (!co_await s->link.connect(s->url)) co_return;
    if (style == AbruptStyle::half_http_upgrade) co_await half_upgrade(env, s, rng);
    else drop(env, s, rng);
    co_return;
  }
  if (style == AbruptStyle::upgrade_then_close) {
    env.book.count(Op::tcp_connect);
    if (!co_await s->link.connect(s->url)) co_return;
    env.book.count(Op::upgrade);
    if (!co_await s->link.upgrade(s->url)) co_return;
    env.book.set_open(s->actor, true, s->url.text());
    co_await leave(env, s, pick_close(rng));
    co_return;
  }
  const bool welcome_first = style == AbruptStyle::welcome_then_close || style == AbruptStyle::welcome_half_frame;
  const bool opened = co_await open_session(env, s, room, 0, welcome_first);
  s->we_close = true;  // whatever the server says from here on is the answer to our rudeness
  if (!opened) {
    s->link.close_fin();
  } else if (style == AbruptStyle::welcome_then_close) {
    const CloseStyle c = pick_close(rng);
    co_await leave(env, s, c == CloseStyle::bye ? CloseStyle::rst : c);
  } else if (style == AbruptStyle::welcome_half_frame || style == AbruptStyle::hello_half_frame) {
    co_await half_frame(env, s, rng);
  } else if (style == AbruptStyle::hello_bye_close) {
    env.book.count(Op::bye);
    const std::string bye = protocol::to_json(protocol::Bye{});
    (void)co_await s->link.send_text(bye);
    s->link.close_fin();
  } else {
    co_await quit_unwaited(env, s, rng);
  }
  (void)co_await wait_for([&] { return !s->reader_running; }, 2.0);
  env.book.set_open(s->actor, false, s->url.text());
  env.book.touch_room(room);
}

}  // namespace embody::sim::chaos
