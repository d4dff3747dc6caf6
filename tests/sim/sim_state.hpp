// What the simulated users share (counters, the latency histogram, the phase flags) and what each
// user keeps for itself. A user's own fields are touched only from its shard's thread until the
// run is over.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "latency_histogram.hpp"
#include "motion.hpp"
#include "sim_options.hpp"
#include <embody/protocol/snapshot_frame.hpp>

namespace embody::sim {

using Clock = std::chrono::steady_clock;

struct Counters {
  std::atomic<uint64_t> bytes_in{0}, bytes_out{0};    // WebSocket payload bytes
  std::atomic<uint64_t> snapshots{0}, poses{0};       // whole run
  std::atomic<uint64_t> text_in{0};                   // control messages received
  std::atomic<uint64_t> errors{0};                    // error messages and undecodable frames
  std::atomic<uint64_t> connect_failures{0};          // TCP, handshake, refused hello
  std::atomic<uint64_t> disconnects{0};               // closed before the end of the run
  std::atomic<uint64_t> unclean_stops{0};             // after the stop: no clean close (a backlog)
  std::atomic<uint64_t> redirects{0};
  std::atomic<uint64_t> late_sends{0};                // pose deadlines the simulator missed
  std::atomic<uint64_t> blocked_sends{0};             // poses dropped: the socket was full
  std::atomic<uint64_t> missing_self{0};              // snapshots without this user's entry
  std::atomic<uint64_t> voice_sent{0};                // voice frames (--talkers)
  std::atomic<uint64_t> voice_heard{0};               // voice records in the snapshots received
  std::atomic<uint64_t> voice_heard_bytes{0};
  std::atomic<uint64_t> voice_heard_own{0};           // records of the listener's own voice (a bug)
  std::atomic<int64_t> connected{0};                  // welcomed and not yet closed
  std::atomic<int64_t> ever_connected{0};
  std::atomic<uint32_t> tick_rate{0};                 // from welcome
};

// First few distinct problems, for the report ("error room_full: ...", "disconnect: ...").
class ProblemLog {
 public:
  void add(std::string what) {
    std::lock_guard lock(mutex_);
    if (items_.size() < 20) items_.push_back(std::move(what));
  }
  std::vector<std::string> items() const {
    std::lock_guard lock(mutex_);
    return items_;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<std::string> items_;
};

struct SimShared {
  SimOptions options;
  std::vector<std::unique_ptr<MotionSource>> motions;
  Counters counters;
  LatencyHistogram latency;           // measurement window
  LatencyHistogram recent;            // cleared every second by the progress line
  LatencyHistogram voice_latency;     // measurement window: a voice frame's send to its arrival
  ProblemLog problems;
  Clock::time_point t0;               // the run's start: ramp offsets and motion time
  std::atomic<int64_t> window_begin_ns{INT64_MAX};  // since t0; poses sent in [begin, end) count
  std::atomic<int64_t> window_end_ns{INT64_MAX};
  std::atomic<bool> stopping{false};  // senders say bye and stop
  int64_t since_t0(Clock::time_point t) const {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(t - t0).count();
  }
  bool in_window(int64_t ns) const {
    return ns >= window_begin_ns.load(std::memory_order_relaxed) && ns < window_end_ns.load(std::memory_order_relaxed);
  }
};

struct SimUser {
  static constexpr size_t kRing = 1024;  // send times by seq; covers 14 s at 72 Hz
  size_t index = 0;
  size_t room = 0;
  uint32_t id = 0;
  bool welcomed = false;
  // Latency bookkeeping.
  uint16_t next_seq = 1;
  // Voice (--talkers).
  bool talker = false;
  uint16_t next_voice_seq = 1;
  int64_t next_voice_ns = 0;             // since t0
  uint16_t last_acked = 0;
  std::array<int64_t, kRing> sent_ns{};  // since t0; -1 = not sent
  // The measurement window.
  uint64_t received = 0;                 // snapshots that arrived in the window
  uint64_t poses_in_window = 0;
  uint32_t first_tick = 0, last_tick = 0;
  int64_t first_ns = 0, last_ns = 0;
  SimUser() { sent_ns.fill(-1); }
};

}  // namespace embody::sim
