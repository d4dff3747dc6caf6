// The chaos mode's ledger: what every actor knows about its own connection (open, room, id, and
// for observers what the server showed it), the operation counters, the findings, and the phase
// the controller has set. Actors write it from the actors' thread, the controller reads it from
// the main thread: one mutex for the records and findings, atomics for the counters and phase.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "chaos_invariants.hpp"
#include "chaos_schedule.hpp"

namespace embody::sim::chaos {

using Clock = std::chrono::steady_clock;

enum class Op : uint8_t {
  tcp_connect, upgrade, hello, welcome, pose, snapshot, snapshot_decoded, text_in, join, set_avatar, ping, pong,
  peer_event, malformed, bye, close_frame, fin, rst, half_upgrade, half_frame, stall, stalled_closed,
  rate_limited, pose_rate, policy_closed, server_closed, redirect, episode, voice, voice_heard,
};
inline constexpr size_t kOps = 30;
std::string_view op_name(Op op);

// The run's phase, set by the controller. pausing: actors finish what they are doing and hold
// still (quiescent) until running again; stopping: everyone leaves for good.
enum class Phase : uint8_t { running, pausing, stopping };

struct Finding {
  std::string kind;         // e.g. "metrics", "members", "well_behaved_error", "server_died"
  std::string description;
  double at_s = 0;          // seconds since the run's start
};

class Book {
 public:
  Book(const std::vector<ActorKind>& kinds, std::string node_url);

  // Actors (their own record only).
  void set_open(size_t actor, bool open, const std::string& url);
  void set_room(size_t actor, const std::string& room, uint32_t id);  // room "" = in no room
  void set_snapshot(size_t actor, std::vector<uint32_t> ids);
  void set_peers(size_t actor, std::set<uint32_t> peers);
  void set_quiescent(size_t actor, bool quiescent);
  void set_done(size_t actor);
  void touch_room(const std::string& room);  // a hello/join/leave of it: its claim's clock restarts

  void count(Op op, uint64_t n = 1) { ops_[static_cast<size_t>(op)].fetch_add(n, std::memory_order_relaxed); }
  void finding(const std::string& kind, const std::string& description);

  Phase phase() const { return phase_.load(); }
  void set_phase(Phase p) { phase_.store(p); }
  double now_s() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

  // Controller.
  Truth truth() const;
  bool all_quiescent() const;  // every actor that is not done
  bool all_done() const;
  std::vector<std::string> unsettled() const;  // "actor 3 (staller)" for the ones not quiescent
  std::map<std::string, double> last_touched() const;
  std::vector<Finding> findings() const;
  uint64_t finding_count() const;
  std::array<uint64_t, kOps> ops() const;
  const std::vector<ActorKind>& kinds() const { return kinds_; }

 private:
  struct Record {
    bool open = false;
    std::string url;             // the node it is connected to (a redirect may move it)
    std::string room;            // "" = in no room
    uint32_t id = 0;
    bool quiescent = false, done = false;
    std::vector<uint32_t> snapshot_ids;
    Clock::time_point snapshot_at{};
    std::set<uint32_t> peers;
  };
  const std::vector<ActorKind> kinds_;
  const std::string node_url_;   // the server whose gauges are checked
  const Clock::time_point t0_ = Clock::now();
  mutable std::mutex mutex_;
  std::vector<Record> records_;
  std::map<std::string, double> touched_;
  std::vector<Finding> findings_;
  uint64_t finding_count_ = 0;
  std::array<std::atomic<uint64_t>, kOps> ops_{};
  std::atomic<Phase> phase_{Phase::running};
};

}  // namespace embody::sim::chaos
