// How a chaos actor's session begins (connect, upgrade, hello, welcome) and ends (bye, close
// frame, TCP close, reset), shared by every kind.
#include "chaos_actor_base.hpp"

#include <embody/protocol/message_json.hpp>

namespace embody::sim::chaos {

namespace {
bool observer(ActorKind k) { return k == ActorKind::well_behaved || k == ActorKind::room_changer; }
}  // namespace

net::awaitable<bool> open_session(ActorEnv& env, const SessionPtr& s, const std::string& room, int receive_buffer,
                                  bool wait_welcome) {
  auto failed = [&](const std::string& step) {
    // Only a kind that does nothing wrong may expect every step to work.
    if (observer(s->kind) || s->kind == ActorKind::staller || s->kind == ActorKind::avatar_flooder ||
        s->kind == ActorKind::ping_flooder || s->kind == ActorKind::pose_flooder)
      env.book.finding("session_refused", s->who() + ": " + step + " (" + s->link.error().message() + ")");
    return false;
  };
  env.book.count(Op::tcp_connect);
  if (!co_await s->link.connect(s->url, receive_buffer)) co_return failed("TCP connect failed");
  env.book.count(Op::upgrade);
  if (!co_await s->link.upgrade(s->url)) co_return failed("WebSocket upgrade failed");
  env.book.set_open(s->actor, true, s->url.text());
  env.book.touch_room(room);
  env.book.count(Op::hello);
  const std::string hello = hello_json(s->actor, room, "");
  if (!co_await s->link.send_text(hello)) co_return failed("hello not written");
  if (!wait_welcome) co_return true;
  start_reader(env, s);
  if (co_await wait_for([&] { return s->welcomes > 0 || s->ended; }, 5.0)) co_return s->welcomes > 0 || !s->redirect.empty();
  if (!s->ended) co_return failed("no welcome within 5 s of hello");
  co_return false;
}

net::awaitable<void> leave(ActorEnv& env, const SessionPtr& s, CloseStyle style) {
  if (!s->room.empty()) env.book.touch_room(s->room);
  if (s->ended) co_return;
  s->we_close = true;
  // A reader sees the end. Not for a close handshake on a link nobody reads (a staller's): Beast's
  // close reads the backlog itself, and a second read started beside it could pick up a frame
  // in the middle (seen as a 'text' message holding a snapshot's bytes); the reader starts after.
  const bool read_after_close = style == CloseStyle::close_frame && !s->reader_running;
  if (!read_after_close) start_reader(env, s);
  switch (style) {
    case CloseStyle::bye: {
      env.book.count(Op::bye);
      static const std::string bye = protocol::to_json(protocol::Bye{});
      if (co_await s->link.send_text(bye) && !co_await wait_for([&] { return s->ended; }, 5.0)) {
        // Not a finding for a staller whose bye waits behind its own unread backlog.
        if (s->kind != ActorKind::staller)
          env.book.finding("no_close_after_bye", s->who() + ": the server did not close within 5 s of bye");
      }
      break;
    }
    case CloseStyle::close_frame:
      env.book.count(Op::close_frame);
      co_await s->link.close_handshake(1000);
      if (read_after_close) start_reader(env, s);
      break;
    case CloseStyle::fin:
      env.book.count(Op::fin);
      s->link.close_fin();
      break;
    case CloseStyle::rst:
      env.book.count(Op::rst);
      s->link.close_rst();
      break;
  }
  if (!co_await wait_for([&] { return s->ended; }, 6.0)) s->link.close_fin();
  (void)co_await wait_for([&] { return s->ended; }, 1.0);
  env.book.set_open(s->actor, false, s->url.text());
  if (!s->room.empty()) env.book.touch_room(s->room);
}

}  // namespace embody::sim::chaos
