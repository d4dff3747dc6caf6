// One simulated user as a coroutine: waits for its ramp slot, connects, says hello, then sends
// pose frames at the rate while reading every snapshot, follows a redirect, and says bye when
// the run stops. Heavy Beast headers stay in the .cpp.
#pragma once

#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/awaitable.hpp>

#include "sim_state.hpp"

namespace embody::sim {

// Runs user `user` to the end of the run. Never throws for network trouble (it is counted in
// shared.counters and logged in shared.problems); runs on `executor` (a strand when the
// simulator has more than one thread).
boost::asio::awaitable<void> run_user(SimShared& shared, SimUser& user);

}  // namespace embody::sim
