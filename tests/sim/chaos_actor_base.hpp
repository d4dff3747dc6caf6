// What the chaos actors share (internal to chaos_*.cpp): the per-connection state a reader and
// its actor's driver both see, bounded waits, the phase hold, message builders, and which errors
// and closes each kind of actor may get from the server (the rest are findings).
#pragma once

#include <boost/asio/awaitable.hpp>
#include <functional>
#include <memory>
#include <set>
#include <string>

#include "chaos_actors.hpp"
#include "chaos_link.hpp"
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/snapshot_frame.hpp>

namespace embody::sim::chaos {

// One connection of one actor. The reader coroutine fills in what the server said; the driver
// reads it between its own steps (same thread, no locks).
struct Session {
  Session(net::any_io_executor ex, size_t actor_index, ActorKind actor_kind)
      : link(ex), actor(actor_index), kind(actor_kind) {}
  Link link;
  size_t actor;
  ActorKind kind;
  WsUrl url;
  std::string room;            // the room of the last welcome ("" before)
  uint32_t id = 0;
  std::set<uint32_t> peers;    // observers: who the room says is there, itself included
  uint64_t welcomes = 0, pongs = 0, errors = 0;
  bool join_pending = false;
  bool reader_running = false;
  bool stop_after_welcome = false;  // stallers: the reader stops once welcomed
  bool ended = false;          // the stream is over (either side)
  bool we_close = false;       // we started the close: whatever the server does next is fine
  std::string redirect;        // a redirect's URL ("" none)
  uint16_t seq = 1;
  uint16_t voice_seq = 1;
  protocol::Snapshot scratch;
  std::string who() const { return "actor " + std::to_string(actor) + " (" + std::string(kind_name(kind)) + ")"; }
};
using SessionPtr = std::shared_ptr<Session>;

net::awaitable<void> sleep_for(double seconds);
// Polls `done` every 20 ms for at most `seconds`; returns its last value. A template taking the
// lambda itself: a std::function temporary inside a co_await expression is what GCC 12's
// coroutines mishandle (as they do aggregate temporaries: every message below is built into a
// named local before it is awaited).
template <class Done>
net::awaitable<bool> wait_for(Done done, double seconds) {
  const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (!done() && Clock::now() < until) co_await sleep_for(0.02);
  co_return done();
}
// At `pausing`: marks the actor quiescent and waits for the phase to change. Returns false when
// the run is stopping.
net::awaitable<bool> hold_if_paused(Book& book, size_t actor);
bool running(const Book& book);

std::string hello_json(size_t actor, const std::string& room, const std::string& avatar);
std::array<uint8_t, protocol::kPoseFrameSize> pose_bytes(const ActorEnv& env, Session& s);
// A voice frame of `size` bytes of packet (PROTOCOL.md 4.5; every chaos actor asks for "voice").
std::vector<uint8_t> voice_bytes(const ActorEnv& env, Session& s, size_t size = 60);

// Whether the server may send error `code` (fatal or not) to this kind, or close it with `close`.
bool error_allowed(ActorKind kind, const std::string& code);
bool close_allowed(ActorKind kind, uint16_t close);

// The reader: every message until the stream ends, checked against the kind's rules; observers
// also decode every snapshot and track the members. Sets s->ended and the Book's record.
net::awaitable<void> read_session(ActorEnv& env, SessionPtr s);
void start_reader(ActorEnv& env, const SessionPtr& s);

// Connects, upgrades, says hello in `room`; with `wait_welcome`, waits (5 s) for the welcome.
// false: something failed on the way (counted; a finding when the kind expects better).
net::awaitable<bool> open_session(ActorEnv& env, const SessionPtr& s, const std::string& room, int receive_buffer,
                                  bool wait_welcome);
// Leaves in `style` and waits (bounded) for the stream to end; the Book's record is closed.
net::awaitable<void> leave(ActorEnv& env, const SessionPtr& s, CloseStyle style);

}  // namespace embody::sim::chaos
