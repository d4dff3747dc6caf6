// Process-wide counters, exported as Prometheus text on /metrics. Counters are relaxed atomics so
// the tick path can bump them without a lock; only the error-code table takes a mutex (errors are
// not on the tick path).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include <embody/os/process_stats.hpp>

namespace embody::server {

class Histogram {
 public:
  // Upper bounds in seconds, ascending; +Inf is implied.
  static constexpr std::array<double, 12> kBounds = {0.00005, 0.0001, 0.00025, 0.0005, 0.001, 0.002,
                                                     0.004,   0.008,  0.014,   0.025,  0.05,  0.1};
  void observe(double seconds);
  std::string render(const std::string& name, const std::string& help) const;

 private:
  std::array<std::atomic<uint64_t>, kBounds.size() + 1> buckets_{};
  std::atomic<uint64_t> count_{0};
  std::atomic<uint64_t> sum_ns_{0};
};

struct Metrics {
  std::atomic<int64_t> connections{0};
  std::atomic<int64_t> rooms{0};
  std::atomic<int64_t> users{0};
  std::atomic<uint64_t> connections_total{0};
  std::atomic<uint64_t> ticks{0};
  std::atomic<uint64_t> tick_overruns{0};
  std::atomic<uint64_t> ik_solves{0};
  std::atomic<uint64_t> ik_ns{0};
  std::atomic<uint64_t> bytes_in{0};
  std::atomic<uint64_t> bytes_out{0};
  std::atomic<uint64_t> frames_in{0};
  std::atomic<uint64_t> frames_out{0};
  std::atomic<uint64_t> snapshots_sent{0};
  std::atomic<uint64_t> snapshots_replaced{0};
  std::atomic<uint64_t> stalled_closed{0};
  // Voice (PROTOCOL.md 4.5): frames admitted from speakers, put into snapshots, written to
  // listeners (frames and packet bytes: one per listener), and dropped, by why.
  std::atomic<uint64_t> voice_received{0};
  std::atomic<uint64_t> voice_bundled{0};
  std::atomic<uint64_t> voice_relayed{0};
  std::atomic<uint64_t> voice_relayed_bytes{0};
  std::atomic<uint64_t> voice_unheard{0};            // no one in the room has "voice"
  std::atomic<uint64_t> voice_dropped_invalid{0};
  std::atomic<uint64_t> voice_dropped_rate{0};
  std::atomic<uint64_t> voice_dropped_forbidden{0};
  std::atomic<uint64_t> voice_dropped_queue_full{0};  // the speaker's queue held 8 frames no tick took
  std::atomic<uint64_t> voice_dropped_no_room{0};     // the speaker was between rooms
  std::atomic<uint64_t> voice_dropped_replaced{0};    // per listener: the snapshot was replaced unsent
  std::atomic<uint64_t> voice_dropped_bytes{0};       // packet bytes of all of the above
  std::atomic<uint64_t> http_requests{0};
  std::atomic<int64_t> avatars{0};
  std::atomic<int64_t> avatars_refused{0};
  std::atomic<uint64_t> avatars_uploaded{0};      // POST /api/avatars answered 201
  std::atomic<uint64_t> avatars_fetched{0};       // uploads of other nodes taken from the cluster's store
  std::atomic<uint64_t> avatar_fetches{0};        // fetches of an unknown id asked for (hello, set_avatar, GET)
  std::atomic<int64_t> redis_up{-1};              // -1: no cluster configured
  std::atomic<uint64_t> redirects{0};
  std::atomic<int64_t> tls{0};                    // 1: https and wss (--tls-cert)
  std::atomic<uint64_t> tls_handshakes_failed{0}; // plain http on the TLS port, bad clients, timeouts
  std::atomic<int64_t> http_connections{0};       // connections that are not WebSockets
  std::atomic<uint64_t> refused_http_cap{0};      // closed at accept: max-http-connections reached
  std::atomic<uint64_t> refused_per_ip{0};        // closed at accept: max-handshakes-per-ip reached
  std::atomic<uint64_t> refused_ws_per_ip{0};     // upgrades refused: max-connections-per-ip reached
  std::atomic<uint64_t> accept_errors{0};         // accept() failures (EMFILE, ...): each one backs off
  Histogram tick_seconds;

  void count_error(const std::string& code);
  uint64_t errors(const std::string& code) const;
  // An upload refused, by its error code (too_large, unsupported_type, not_humanoid, ...).
  void count_upload_refused(const std::string& reason);
  // One avatar worker run (avatars/avatar_loader), by its result: loaded, bad_model,
  // not_humanoid, or how it failed (crashed, memory, cpu_time, wall_time, bad_answer, unavailable).
  void count_avatar_worker_run(const std::string& result, double seconds, size_t peak_resident_bytes);
  std::string render() const;

 private:
  mutable std::mutex errors_mutex_;
  std::map<std::string, uint64_t> errors_;
  std::map<std::string, uint64_t> uploads_refused_;
  std::map<std::string, uint64_t> worker_runs_;
  double worker_seconds_ = 0;
  size_t worker_peak_resident_ = 0;
};

using embody::process_cpu_seconds;
using embody::process_resident_bytes;

}  // namespace embody::server
