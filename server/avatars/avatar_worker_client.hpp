// The server's side of the avatar worker (worker/worker_main.cpp): starts one embody-avatar-worker
// process per file, hands it the bytes on its stdin, reads its answer from its stdout, and
// enforces what the worker cannot be trusted to enforce on itself: a wall-clock deadline, a bound
// on its resident memory (the only memory bound in a sanitizer build) and on its answer's size,
// and CPU and address-space limits set from outside as well (prlimit) as from inside.
//
// A worker that dies, overruns or answers nonsense is a refusal the caller turns into 422
// bad_model; the server itself never parses the file. run() blocks the calling thread for the
// worker's life: call it from the avatar threads (avatars/avatar_uploads, the start), never from
// an I/O or room thread.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "worker/worker_format.hpp"

namespace embody::server {

struct WorkerSettings {
  std::filesystem::path program;       // embody-avatar-worker (default: beside the server's binary)
  size_t memory_bytes = 256u << 20;    // --avatar-worker-memory (MB on the command line)
  unsigned cpu_seconds = 10;           // --avatar-worker-seconds
  // Killed at this wall-clock age whatever it is doing (0: twice the CPU time, plus a second:
  // a worker that sleeps or waits uses no CPU and must still end).
  double wall_seconds = 0;
  size_t max_answer_bytes = 64u << 20;
};

// The worker beside this process's own binary (/proc/self/exe), as the build and the container
// lay them out.
std::filesystem::path default_worker_program();

struct WorkerRun {
  enum class Status {
    answered,      // `answer` holds a checked answer (which may itself be a refusal)
    crashed,       // died by a signal or exited with an error (`detail` says which)
    memory,        // over the memory limit (its allocation failed, or its resident set grew past it)
    cpu_time,      // over the CPU-time limit
    wall_time,     // still running at the deadline
    bad_answer,    // an answer the server refused (`detail` says why)
    unavailable,   // the worker could not be started
  } status = Status::unavailable;
  std::optional<worker::WorkerAnswer> answer;
  std::string detail;
  double seconds = 0;                  // wall-clock time from start to exit
  size_t peak_resident_bytes = 0;      // as sampled while it ran
};

// The stable name of a status ("crashed", "memory", ...), for metrics and refusal bodies.
const char* status_name(WorkerRun::Status status);

// What a refused run means to the person who sent the file, e.g. "the file crashed the avatar
// loader (signal 11, Segmentation fault)" or "the file exceeded the avatar loader's memory limit
// (384 MB)". Empty for an answered run.
std::string refusal_message(const WorkerRun& run, const WorkerSettings& settings);

class AvatarWorkerClient {
 public:
  explicit AvatarWorkerClient(WorkerSettings settings);
  // Runs one worker on `request` to its end. Thread-safe: each call is its own process.
  WorkerRun run(const worker::WorkerRequest& request) const;
  // Starts a worker with --probe: what its sandbox holds on this machine (the start log says it).
  WorkerRun probe() const;
  const WorkerSettings& settings() const { return settings_; }

 private:
  // `max_nodes`: the most nodes the answer's skeleton may have.
  WorkerRun run_program(const std::vector<std::string>& extra_args, const std::vector<uint8_t>& input, size_t max_nodes) const;
  WorkerSettings settings_;
};

}  // namespace embody::server
