// The main thread's clock during a load run: the ramp and settle, then the measurement window,
// a progress line every second. The window starts when the ramp and settle are over and lasts
// --duration from its actual start (a slow /metrics answer must not eat into it).
#pragma once

#include <optional>

#include "report.hpp"
#include "sim_state.hpp"

namespace embody::sim {

// One scrape of the server's /metrics into `into`; a failure goes to samples.errors.
void take_sample(const SimOptions& o, ServerSamples& samples, std::optional<MetricValues>& into);

class SimClock {
 public:
  SimClock(SimShared& sh, ServerSamples& server) : sh_(sh), server_(server) {}
  // Returns at the end of the window, with the server sampled at both ends and the simulator's
  // own CPU over it. The users are still connected: stopping them is the caller's.
  RunTimes run();

 private:
  struct Totals {  // the counters at the last progress line
    uint64_t snapshots = 0, poses = 0, bytes_in = 0, bytes_out = 0;
  };

  double elapsed() const;
  void sleep_until_next_event(int second, double end_at);
  double open_window();  // returns when the window ends, in seconds since t0
  void close_window(RunTimes& times);
  void print_progress(double t, const char* phase);

  SimShared& sh_;
  ServerSamples& server_;
  bool window_open_ = false;
  Clock::time_point window_begin_{};
  double cpu_begin_ = 0;
  Totals last_;
};

}  // namespace embody::sim
