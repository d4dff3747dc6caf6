#include "report.hpp"

#include <algorithm>
#include <cmath>

namespace embody::sim {

Missed missed_of(const SimUser& u, double tick_rate, double window_s, bool tick_numbers) {
  Missed m;
  m.received = u.received;
  if (!u.welcomed) return m;
  if (u.received == 0) {
    m.expected = static_cast<uint64_t>(std::llround(window_s * tick_rate));
    return m;
  }
  const uint64_t by_ticks = tick_numbers ? static_cast<uint64_t>(u.last_tick - u.first_tick) + 1 : 0;
  const uint64_t by_time =
      static_cast<uint64_t>(std::llround(static_cast<double>(u.last_ns - u.first_ns) / 1e9 * tick_rate)) + 1;
  m.expected = std::max({by_ticks, by_time, u.received});
  return m;
}

nlohmann::json build_report(const SimShared& sh, const std::vector<SimUser>& users, const ServerSamples& server,
                            const RunTimes& times) {
  const SimOptions& o = sh.options;
  const Counters& c = sh.counters;
  const bool echo = o.mode == SimMode::echo;
  const double tick_rate = echo || c.tick_rate.load() == 0 ? o.rate : static_cast<double>(c.tick_rate.load());
  uint64_t expected = 0, received = 0, without = 0, welcomed = 0, poses_in_window = 0;
  for (const auto& u : users) {
    if (!u.welcomed) continue;
    ++welcomed;
    Missed m = missed_of(u, tick_rate, times.window_s, !echo);
    // The floor answers each pose: a missed reply is a pose that got none.
    if (echo) m.expected = std::max(u.poses_in_window, u.received);
    expected += m.expected;
    received += m.received;
    poses_in_window += u.poses_in_window;
    if (u.received == 0) ++without;
  }
  nlohmann::json j;
  j["mode"] = echo ? "echo" : "embody";
  j["url"] = o.url.text();
  j["users"] = o.users;
  j["rooms"] = o.rooms;
  j["rate_hz"] = o.rate;
  j["tick_rate"] = tick_rate;
  j["duration_s"] = o.duration;
  j["window_s"] = times.window_s;
  j["ramp_s"] = o.ramp;
  j["threads"] = o.threads;
  nlohmann::json motions = nlohmann::json::array();
  for (const auto& m : sh.motions) motions.push_back(m->describe());
  j["motion"] = motions;
  j["connected"] = welcomed;
  j["connect_failures"] = c.connect_failures.load();
  j["users_without_snapshots"] = without;
  const auto& h = sh.latency;
  j["latency_ms"] = {{"p50", h.percentile_ms(0.50)}, {"p90", h.percentile_ms(0.90)},  {"p99", h.percentile_ms(0.99)},
                     {"p999", h.percentile_ms(0.999)}, {"max", h.max_ms()}, {"mean", h.mean_ms()},
                     {"samples", h.count()}};
  const double user_seconds = static_cast<double>(welcomed) * times.window_s;
  j["snapshots_per_user_per_s"] = user_seconds > 0 ? static_cast<double>(received) / user_seconds : 0.0;
  j["poses_per_user_per_s"] = user_seconds > 0 ? static_cast<double>(poses_in_window) / user_seconds : 0.0;
  j["snapshots_received"] = received;
  j["snapshots_expected"] = expected;
  j["missed_ratio"] = expected ? static_cast<double>(expected - std::min(expected, received)) / expected : 0.0;
  j["bytes_in"] = c.bytes_in.load();
  j["bytes_out"] = c.bytes_out.load();
  j["errors"] = c.errors.load();
  j["disconnects"] = c.disconnects.load();
  j["unclean_stops"] = c.unclean_stops.load();
  j["redirects"] = c.redirects.load();
  j["late_sends"] = c.late_sends.load();
  j["blocked_sends"] = c.blocked_sends.load();
  j["snapshots_missing_self"] = c.missing_self.load();
  j["problems"] = sh.problems.items();
  j["sim"] = {{"cpu_seconds", times.sim_cpu_s},
              {"cpu_per_user_tick_us", user_seconds > 0 ? times.sim_cpu_s / (user_seconds * tick_rate) * 1e6 : 0.0},
              {"rss_bytes", times.sim_rss_bytes}};
  j["load_average_1m"] = times.load_average;

  nlohmann::json s;
  s["scrape_errors"] = server.errors;
  if (server.begin && server.end) {
    const auto& b = *server.begin;
    const auto& e = *server.end;
    const double cpu = metric(e, "process_cpu_seconds_total") - metric(b, "process_cpu_seconds_total");
    s["tick_overruns"] = metric(e, "embody_tick_overruns_total") - metric(b, "embody_tick_overruns_total");
    s["cpu_seconds"] = cpu;
    s["cpu_cores"] = times.window_s > 0 ? cpu / times.window_s : 0.0;
    s["cpu_per_user_tick_us"] = user_seconds > 0 ? cpu / (user_seconds * tick_rate) * 1e6 : 0.0;
    s["ticks"] = metric(e, "embody_ticks_total") - metric(b, "embody_ticks_total");
    s["snapshots_sent"] = metric(e, "embody_snapshots_sent_total") - metric(b, "embody_snapshots_sent_total");
    // Per unit of work actually done (an overloaded server runs fewer ticks than the nominal
    // users x rate): CPU per snapshot written (the floor: per reply written).
    const double written = echo ? metric(e, "embody_frames_out_total") - metric(b, "embody_frames_out_total")
                                : metric(e, "embody_snapshots_sent_total") - metric(b, "embody_snapshots_sent_total");
    s["frames_written"] = written;
    s["cpu_per_snapshot_us"] = written > 0 ? cpu / written * 1e6 : 0.0;
    s["snapshots_replaced"] = metric(e, "embody_snapshots_replaced_total") - metric(b, "embody_snapshots_replaced_total");
    s["ik_seconds"] = metric(e, "embody_ik_seconds_total") - metric(b, "embody_ik_seconds_total");
    s["errors"] = metric_sum(e, "embody_errors_total") - metric_sum(b, "embody_errors_total");
    s["stalled_closed"] = metric(e, "embody_stalled_closed_total") - metric(b, "embody_stalled_closed_total");
    const double tc = metric(e, "embody_tick_duration_seconds_count") - metric(b, "embody_tick_duration_seconds_count");
    const double ts = metric(e, "embody_tick_duration_seconds_sum") - metric(b, "embody_tick_duration_seconds_sum");
    s["tick_mean_ms"] = tc > 0 ? ts / tc * 1e3 : 0.0;
    s["rss_bytes"] = metric(e, "process_resident_memory_bytes");
    s["connections"] = metric(e, "embody_connections", static_cast<double>(welcomed));
  } else {
    s["tick_overruns"] = nullptr;
    s["cpu_seconds"] = nullptr;
  }
  if (server.baseline && server.begin) {
    const double base = metric(*server.baseline, "process_resident_memory_bytes");
    const double now = metric(*server.begin, "process_resident_memory_bytes");
    s["rss_baseline_bytes"] = base;
    s["memory_per_connection_bytes"] = welcomed ? (now - base) / static_cast<double>(welcomed) : 0.0;
  }
  j["server"] = s;
  return j;
}

}  // namespace embody::sim
