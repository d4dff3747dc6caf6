// The walls the avatar worker puts up around itself before it reads a byte of the file, as a
// browser's image decoder does: what a hostile file can make the parser do is then bounded by
// what the process may still do, which is read its stdin, write its stdout and stderr, use
// memory up to a limit and CPU up to a limit. Each wall is kept when the kernel lacks another.
#pragma once

#include <cstddef>

#include "worker/worker_format.hpp"

namespace embody::worker {

struct SandboxSettings {
  size_t memory_bytes = 0;   // RLIMIT_AS (0: none); skipped in sanitizer builds (see .cpp)
  unsigned cpu_seconds = 0;  // RLIMIT_CPU (0: none); the kernel sends SIGKILL past it
};

// In order: every descriptor but 0, 1 and 2 closed; the working folder an empty one that no
// longer exists (nothing can be created in it); no core files, few descriptors; the memory and
// CPU limits (no file-size limit: stderr may be the server's log file, and a sanitizer's report
// must reach it); no new privileges; Landlock with no file system access at all; a
// seccomp filter that answers EPERM to every system call but those reading and writing open
// descriptors, managing memory, signals and time. Says what it managed.
SandboxReport enter_sandbox(const SandboxSettings& settings);

}  // namespace embody::worker
