#include "sim_clock.hpp"

#include <cstdio>
#include <cstdlib>
#include <thread>

#include <embody/os/process_stats.hpp>

namespace embody::sim {

namespace {

double load_average() {
  double l[1] = {-1};
  return getloadavg(l, 1) == 1 ? l[0] : -1;
}

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

void take_sample(const SimOptions& o, ServerSamples& samples, std::optional<MetricValues>& into) {
  std::string error;
  into = scrape_metrics(o.url, error);
  if (!into) samples.errors.push_back(error);
}

RunTimes SimClock::run() {
  const SimOptions& o = sh_.options;
  const double begin_at = o.ramp + o.settle;
  double end_at = begin_at + o.duration;
  int second = 1;
  while (elapsed() < end_at) {
    sleep_until_next_event(second, window_open_ ? end_at : begin_at);
    const double t = elapsed();
    if (!window_open_ && t >= begin_at) end_at = open_window();
    if (t >= second) {
      if (!o.quiet) print_progress(elapsed(), t < o.ramp ? "ramp" : t < begin_at ? "settle" : "measure");
      ++second;
    }
  }
  RunTimes times;
  close_window(times);
  return times;
}

double SimClock::elapsed() const { return std::chrono::duration<double>(Clock::now() - sh_.t0).count(); }

// The next progress line or the window's next edge, whichever comes first.
void SimClock::sleep_until_next_event(int second, double edge) {
  std::this_thread::sleep_until(sh_.t0 + seconds(std::min<double>(second, edge)));
}

double SimClock::open_window() {
  window_open_ = true;
  const auto asked = Clock::now();
  sh_.window_begin_ns = sh_.since_t0(asked);
  take_sample(sh_.options, server_, server_.begin);
  // The server's CPU and memory are read from the scrape: the window is counted from its answer.
  const auto answered = Clock::now();
  if (answered - asked > std::chrono::milliseconds(500))
    sh_.problems.add("/metrics took " + std::to_string(std::chrono::duration<double>(answered - asked).count()) +
                     " s to answer at the window's start");
  window_begin_ = answered;
  sh_.window_begin_ns = sh_.since_t0(window_begin_);
  cpu_begin_ = process_cpu_seconds();
  return std::chrono::duration<double>(answered - sh_.t0).count() + sh_.options.duration;
}

void SimClock::close_window(RunTimes& times) {
  const auto window_end = Clock::now();
  sh_.window_end_ns = sh_.since_t0(window_end);
  times.sim_cpu_s = process_cpu_seconds() - cpu_begin_;
  take_sample(sh_.options, server_, server_.end);
  times.window_s = std::chrono::duration<double>(window_end - window_begin_).count();
  times.sim_rss_bytes = static_cast<double>(process_resident_bytes());
  times.load_average = load_average();
}

void SimClock::print_progress(double t, const char* phase) {
  const auto& c = sh_.counters;
  const Totals now{c.snapshots.load(), c.poses.load(), c.bytes_in.load(), c.bytes_out.load()};
  const int64_t connected = c.connected.load();
  const double per_user = connected > 0 ? static_cast<double>(now.snapshots - last_.snapshots) / connected : 0.0;
  std::fprintf(stderr,
               "[sim] %6.1fs %-7s connected %lld/%zu  snap/user/s %5.1f  poses/s %6llu  in %6.1f MB/s  out %5.2f MB/s"
               "  latency(1s) p50 %5.2f p99 %6.2f max %6.2f ms  errors %llu  disc %llu  late %llu\n",
               t, phase, static_cast<long long>(connected), sh_.options.users, per_user,
               static_cast<unsigned long long>(now.poses - last_.poses), (now.bytes_in - last_.bytes_in) / 1e6,
               (now.bytes_out - last_.bytes_out) / 1e6, sh_.recent.percentile_ms(0.5), sh_.recent.percentile_ms(0.99),
               sh_.recent.max_ms(), static_cast<unsigned long long>(c.errors.load()),
               static_cast<unsigned long long>(c.disconnects.load()),
               static_cast<unsigned long long>(c.late_sends.load()));
  sh_.recent.clear();
  last_ = now;
}

}  // namespace embody::sim
