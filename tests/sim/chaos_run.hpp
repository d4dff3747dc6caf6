// The chaos run's controller (main thread): starts the actors on their own thread, watches the
// server the whole time (process, /healthz), pauses the actors for quiescent checkpoints
// (/metrics gauges, room members, Redis claims), and at the end makes everyone leave and checks
// that the server is back where it started (no users, no rooms, memory, no claims).
#pragma once

#include <string>
#include <vector>

#include "chaos_options.hpp"

namespace embody::sim::chaos {

// Runs the chaos mode; returns the process exit code (0: no finding, 1: findings, 2: usage).
int run_chaos(const ChaosOptions& options);
// embody-sim's entry for --chaos: parses, runs, prints.
int chaos_main(const std::vector<std::string>& args);

}  // namespace embody::sim::chaos
