// A load run (embody-sim without --chaos): the main thread keeps the clock (ramp, settle, window,
// stop), prints a progress line every second and reads the server's /metrics; one or two worker
// threads (shards, each with an io_context of its own: user_session.hpp) run the users'
// coroutines and a pacer that sends their poses.
#pragma once

#include "sim_options.hpp"

namespace embody::sim {

// Runs the load test and prints its report (and writes it to options.json_path). Returns the
// process exit code: 0 every user connected and nothing failed, 1 the server's /metrics cannot be
// read, 2 a bad --motion, 3 the run had errors, disconnects or missing users.
int run_load(const SimOptions& options);

}  // namespace embody::sim
