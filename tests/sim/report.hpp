// The end-of-run JSON report: per-user snapshot accounting folded into totals, latency
// percentiles, and the server's own counters over the measurement window.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "metrics_scrape.hpp"
#include "sim_state.hpp"

namespace embody::sim {

struct ServerSamples {
  std::optional<MetricValues> baseline;  // before the first user connected
  std::optional<MetricValues> begin;     // at the start of the measurement window
  std::optional<MetricValues> end;       // at its end
  std::vector<std::string> errors;       // scrapes that failed
};

struct RunTimes {
  double window_s = 0;        // length of the measurement window
  double sim_cpu_s = 0;       // the simulator's own CPU over the window
  double sim_rss_bytes = 0;
  double load_average = -1;   // 1-minute load average at the end (other work on the machine)
};

// Snapshot accounting of one user over the window: received, and expected = the larger of the
// ticks between its first and last snapshot and the periods between their arrival times (the
// second catches ticks the server skipped after an overrun, which do not advance the counter).
struct Missed {
  uint64_t expected = 0;
  uint64_t received = 0;
};
Missed missed_of(const SimUser& u, double tick_rate, double window_s, bool tick_numbers);

nlohmann::json build_report(const SimShared& shared, const std::vector<SimUser>& users, const ServerSamples& server,
                            const RunTimes& times);

}  // namespace embody::sim
