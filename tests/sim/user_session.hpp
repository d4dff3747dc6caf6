// The simulated users of one simulator thread (a shard): each user is a coroutine that waits for
// its ramp slot, connects, says hello, reads every message until its stream closes and follows a
// redirect; one pacer per shard sends every user's pose frames at their deadlines and says bye
// when the run stops. A shard owns its io_context (one thread, no strands, no locks between its
// users). The WebSocket framing is the simulator's own (ws_client_framing.hpp), not Beast's
// stream: a read takes whatever the socket holds (up to 64 KB, many frames at once), a pose goes
// out with one non-blocking send, and a snapshot is checked and searched for the user's own entry
// with protocol/snapshot_scan.hpp, without decoding it (one in 256 per user is decoded in full).
// The implementation is Shard::Impl (shard_impl.hpp), which keeps Asio's heavy headers out of here.
#pragma once

#include <boost/asio/io_context.hpp>
#include <exception>
#include <functional>
#include <memory>

#include "sim_state.hpp"

namespace embody::sim {

class Shard {
 public:
  Shard(SimShared& shared, boost::asio::io_context& ioc);
  ~Shard();
  Shard(const Shard&) = delete;
  Shard& operator=(const Shard&) = delete;

  // Starts user `user` (ramp, connect, hello, read to the end); `done` runs when it has ended.
  // Network trouble never throws: it is counted in shared.counters and logged in shared.problems.
  void spawn_user(SimUser& user, std::function<void(std::exception_ptr)> done);
  // Starts the pacer: pose frames for every welcomed user until shared.stopping, then bye.
  void spawn_pacer(std::function<void(std::exception_ptr)> done);
  // Adds the shard's own counts to shared.counters. The shard's thread does this as it runs;
  // call it once more after that thread has stopped.
  void flush_counters();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace embody::sim
