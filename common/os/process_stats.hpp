// This process's own CPU time and resident memory (the server's /metrics, the simulator's report,
// the load benchmark's echo floor all read the same numbers the same way).
#pragma once

#include <cstdint>

namespace embody {

// User + system CPU time in seconds.
double process_cpu_seconds();
// Resident memory in bytes (from /proc/self/statm; 0 where it cannot be read).
uint64_t process_resident_bytes();

}  // namespace embody
