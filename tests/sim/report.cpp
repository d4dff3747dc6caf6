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

namespace {

// The per-user accounting folded into totals.
struct UserTotals {
  uint64_t expected = 0, received = 0, without = 0, welcomed = 0, poses_in_window = 0;
};

UserTotals fold_users(const std::vector<SimUser>& users, double tick_rate, double window_s, bool echo) {
  UserTotals t;
  for (const auto& u : users) {
    if (!u.welcomed) continue;
    ++t.welcomed;
    Missed m = missed_of(u, tick_rate, window_s, !echo);
    // The floor answers each pose: a missed reply is a pose that got none.
    if (echo) m.expected = std::max(u.poses_in_window, u.received);
    t.expected += m.expected;
    t.received += m.received;
    t.poses_in_window += u.poses_in_window;
    if (u.received == 0) ++t.without;
  }
  return t;
}

void add_settings(nlohmann::json& j, const SimShared& sh, double tick_rate, const RunTimes& times) {
  const SimOptions& o = sh.options;
  j["mode"] = o.mode == SimMode::echo ? "echo" : "embody";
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
}

// What the users saw: connections, latency, snapshots, bytes, errors, and the simulator's cost.
void add_client_side(nlohmann::json& j, const SimShared& sh, const UserTotals& t, double tick_rate,
                     const RunTimes& times) {
  const Counters& c = sh.counters;
  j["connected"] = t.welcomed;
  j["connect_failures"] = c.connect_failures.load();
  j["users_without_snapshots"] = t.without;
  const auto& h = sh.latency;
  j["latency_ms"] = {{"p50", h.percentile_ms(0.50)}, {"p90", h.percentile_ms(0.90)},  {"p99", h.percentile_ms(0.99)},
                     {"p999", h.percentile_ms(0.999)}, {"max", h.max_ms()}, {"mean", h.mean_ms()},
                     {"samples", h.count()}};
  const double user_seconds = static_cast<double>(t.welcomed) * times.window_s;
  j["snapshots_per_user_per_s"] = user_seconds > 0 ? static_cast<double>(t.received) / user_seconds : 0.0;
  j["poses_per_user_per_s"] = user_seconds > 0 ? static_cast<double>(t.poses_in_window) / user_seconds : 0.0;
  j["snapshots_received"] = t.received;
  j["snapshots_expected"] = t.expected;
  j["missed_ratio"] =
      t.expected ? static_cast<double>(t.expected - std::min(t.expected, t.received)) / t.expected : 0.0;
  j["bytes_in"] = c.bytes_in.load();
  j["bytes_out"] = c.bytes_out.load();
  j["errors"] = c.errors.load();
  j["disconnects"] = c.disconnects.load();
  j["unclean_stops"] = c.unclean_stops.load();
  j["redirects"] = c.redirects.load();
  j["late_sends"] = c.late_sends.load();
  j["blocked_sends"] = c.blocked_sends.load();
  j["snapshots_missing_self"] = c.missing_self.load();
  if (sh.options.talkers > 0) {
    const auto& v = sh.voice_latency;
    j["voice"] = {{"talkers", sh.options.talkers},
                  {"frames_sent", c.voice_sent.load()},
                  {"records_heard", c.voice_heard.load()},
                  {"bytes_heard", c.voice_heard_bytes.load()},
                  {"own_records_heard", c.voice_heard_own.load()},
                  {"latency_ms", {{"p50", v.percentile_ms(0.50)}, {"p99", v.percentile_ms(0.99)}, {"max", v.max_ms()},
                                  {"samples", v.count()}}}};
  }
  j["problems"] = sh.problems.items();
  j["sim"] = {{"cpu_seconds", times.sim_cpu_s},
              {"cpu_per_user_tick_us", user_seconds > 0 ? times.sim_cpu_s / (user_seconds * tick_rate) * 1e6 : 0.0},
              {"rss_bytes", times.sim_rss_bytes}};
  j["load_average_1m"] = times.load_average;
}

// The server's counters over the window: the difference of the scrapes at its two ends.
nlohmann::json server_window(const MetricValues& b, const MetricValues& e, double user_seconds, double tick_rate,
                             double window_s, bool echo, uint64_t welcomed) {
  auto delta = [&](const char* name) { return metric(e, name) - metric(b, name); };
  nlohmann::json s;
  const double cpu = delta("process_cpu_seconds_total");
  s["tick_overruns"] = delta("embody_tick_overruns_total");
  s["cpu_seconds"] = cpu;
  s["cpu_cores"] = window_s > 0 ? cpu / window_s : 0.0;
  s["cpu_per_user_tick_us"] = user_seconds > 0 ? cpu / (user_seconds * tick_rate) * 1e6 : 0.0;
  s["ticks"] = delta("embody_ticks_total");
  s["snapshots_sent"] = delta("embody_snapshots_sent_total");
  // Per unit of work actually done (an overloaded server runs fewer ticks than the nominal
  // users x rate): CPU per snapshot written (the floor: per reply written).
  const double written = echo ? delta("embody_frames_out_total") : delta("embody_snapshots_sent_total");
  s["frames_written"] = written;
  s["cpu_per_snapshot_us"] = written > 0 ? cpu / written * 1e6 : 0.0;
  s["snapshots_replaced"] = delta("embody_snapshots_replaced_total");
  s["ik_seconds"] = delta("embody_ik_seconds_total");
  s["errors"] = metric_sum(e, "embody_errors_total") - metric_sum(b, "embody_errors_total");
  s["stalled_closed"] = delta("embody_stalled_closed_total");
  s["voice_received"] = delta("embody_voice_frames_received_total");
  s["voice_relayed"] = delta("embody_voice_frames_relayed_total");
  s["voice_relayed_bytes"] = delta("embody_voice_bytes_relayed_total");
  s["voice_dropped"] = metric_sum(e, "embody_voice_frames_dropped_total") - metric_sum(b, "embody_voice_frames_dropped_total");
  const double tc = delta("embody_tick_duration_seconds_count");
  const double ts = delta("embody_tick_duration_seconds_sum");
  s["tick_mean_ms"] = tc > 0 ? ts / tc * 1e3 : 0.0;
  s["rss_bytes"] = metric(e, "process_resident_memory_bytes");
  s["connections"] = metric(e, "embody_connections", static_cast<double>(welcomed));
  return s;
}

nlohmann::json server_side(const ServerSamples& server, const UserTotals& t, double tick_rate,
                           const RunTimes& times, bool echo) {
  nlohmann::json s;
  if (server.begin && server.end) {
    const double user_seconds = static_cast<double>(t.welcomed) * times.window_s;
    s = server_window(*server.begin, *server.end, user_seconds, tick_rate, times.window_s, echo, t.welcomed);
  } else {
    s["tick_overruns"] = nullptr;
    s["cpu_seconds"] = nullptr;
  }
  s["scrape_errors"] = server.errors;
  if (server.baseline && server.begin) {
    const double base = metric(*server.baseline, "process_resident_memory_bytes");
    const double now = metric(*server.begin, "process_resident_memory_bytes");
    s["rss_baseline_bytes"] = base;
    s["memory_per_connection_bytes"] = t.welcomed ? (now - base) / static_cast<double>(t.welcomed) : 0.0;
  }
  return s;
}

}  // namespace

nlohmann::json build_report(const SimShared& sh, const std::vector<SimUser>& users, const ServerSamples& server,
                            const RunTimes& times) {
  const Counters& c = sh.counters;
  const bool echo = sh.options.mode == SimMode::echo;
  const double tick_rate =
      echo || c.tick_rate.load() == 0 ? sh.options.rate : static_cast<double>(c.tick_rate.load());
  const UserTotals totals = fold_users(users, tick_rate, times.window_s, echo);
  nlohmann::json j;
  add_settings(j, sh, tick_rate, times);
  add_client_side(j, sh, totals, tick_rate, times);
  j["server"] = server_side(server, totals, tick_rate, times, echo);
  return j;
}

}  // namespace embody::sim
