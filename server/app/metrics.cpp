#include "app/metrics.hpp"

#include <algorithm>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace embody::server {

void Histogram::observe(double seconds) {
  size_t i = 0;
  while (i < kBounds.size() && seconds > kBounds[i]) ++i;
  buckets_[i].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(static_cast<uint64_t>(seconds * 1e9), std::memory_order_relaxed);
}

std::string Histogram::render(const std::string& name, const std::string& help) const {
  std::ostringstream s;
  s << "# HELP " << name << " " << help << "\n# TYPE " << name << " histogram\n";
  uint64_t cumulative = 0;
  for (size_t i = 0; i < kBounds.size(); ++i) {
    cumulative += buckets_[i].load(std::memory_order_relaxed);
    s << name << "_bucket{le=\"" << kBounds[i] << "\"} " << cumulative << "\n";
  }
  cumulative += buckets_[kBounds.size()].load(std::memory_order_relaxed);
  s << name << "_bucket{le=\"+Inf\"} " << cumulative << "\n";
  s << name << "_sum " << sum_ns_.load(std::memory_order_relaxed) / 1e9 << "\n";
  s << name << "_count " << count_.load(std::memory_order_relaxed) << "\n";
  return s.str();
}

void Metrics::count_error(const std::string& code) {
  std::lock_guard lock(errors_mutex_);
  ++errors_[code];
}

void Metrics::count_upload_refused(const std::string& reason) {
  std::lock_guard lock(errors_mutex_);
  ++uploads_refused_[reason];
}

void Metrics::count_avatar_worker_run(const std::string& result, double seconds, size_t peak_resident_bytes) {
  std::lock_guard lock(errors_mutex_);
  ++worker_runs_[result];
  worker_seconds_ += seconds;
  worker_peak_resident_ = std::max(worker_peak_resident_, peak_resident_bytes);
}

uint64_t Metrics::errors(const std::string& code) const {
  std::lock_guard lock(errors_mutex_);
  auto it = errors_.find(code);
  return it == errors_.end() ? 0 : it->second;
}

namespace {

void line(std::ostringstream& s, const char* name, const char* type, const char* help, double value) {
  s << "# HELP " << name << " " << help << "\n# TYPE " << name << " " << type << "\n" << name << " " << value << "\n";
}

}  // namespace

std::string Metrics::render() const {
  std::ostringstream s;
  s.precision(12);
  line(s, "embody_connections", "gauge", "open WebSocket connections", connections.load());
  line(s, "embody_connections_total", "counter", "WebSocket connections accepted", connections_total.load());
  line(s, "embody_rooms", "gauge", "rooms with at least one user", rooms.load());
  line(s, "embody_users", "gauge", "users in rooms", users.load());
  line(s, "embody_avatars", "gauge", "avatars in the catalog", avatars.load());
  line(s, "embody_avatars_refused", "gauge", "avatar files refused at start", avatars_refused.load());
  line(s, "embody_avatars_uploaded_total", "counter", "avatars uploaded (POST /api/avatars answered 201)", avatars_uploaded.load());
  line(s, "embody_avatars_fetched_total", "counter", "avatars uploaded on other nodes, taken from the cluster's store", avatars_fetched.load());
  line(s, "embody_avatar_fetches_total", "counter", "fetches from the cluster's store asked for an avatar id this node lacks",
       avatar_fetches.load());
  s << "# HELP embody_avatars_refused_total uploads refused, by error code\n# TYPE embody_avatars_refused_total counter\n";
  {
    std::lock_guard lock(errors_mutex_);
    for (const auto& [reason, n] : uploads_refused_) s << "embody_avatars_refused_total{reason=\"" << reason << "\"} " << n << "\n";
    s << "# HELP embody_avatar_worker_runs_total avatar files loaded in a worker process, by result\n"
         "# TYPE embody_avatar_worker_runs_total counter\n";
    for (const auto& [result, n] : worker_runs_) s << "embody_avatar_worker_runs_total{result=\"" << result << "\"} " << n << "\n";
    s << "# HELP embody_avatar_worker_seconds_total wall-clock time of every avatar worker run\n"
         "# TYPE embody_avatar_worker_seconds_total counter\nembody_avatar_worker_seconds_total "
      << worker_seconds_ << "\n";
    s << "# HELP embody_avatar_worker_peak_resident_bytes the most resident memory any avatar worker was seen using\n"
         "# TYPE embody_avatar_worker_peak_resident_bytes gauge\nembody_avatar_worker_peak_resident_bytes "
      << worker_peak_resident_ << "\n";
  }
  line(s, "embody_ticks_total", "counter", "room ticks run", ticks.load());
  line(s, "embody_tick_overruns_total", "counter", "room ticks that missed their deadline", tick_overruns.load());
  s << tick_seconds.render("embody_tick_duration_seconds", "time to run one room tick (IK + encode + hand-off)");
  line(s, "embody_ik_solves_total", "counter", "IK solves", ik_solves.load());
  line(s, "embody_ik_seconds_total", "counter", "time spent in IK", ik_ns.load() / 1e9);
  line(s, "embody_bytes_in_total", "counter", "WebSocket payload bytes received", bytes_in.load());
  line(s, "embody_bytes_out_total", "counter", "WebSocket payload bytes sent", bytes_out.load());
  line(s, "embody_frames_in_total", "counter", "WebSocket messages received", frames_in.load());
  line(s, "embody_frames_out_total", "counter", "WebSocket messages sent", frames_out.load());
  line(s, "embody_snapshots_sent_total", "counter", "snapshots written to clients", snapshots_sent.load());
  line(s, "embody_snapshots_replaced_total", "counter", "pending snapshots replaced by a newer one (slow clients)", snapshots_replaced.load());
  line(s, "embody_stalled_closed_total", "counter", "clients closed for not draining", stalled_closed.load());
  line(s, "embody_voice_frames_received_total", "counter", "voice frames admitted from speakers", voice_received.load());
  line(s, "embody_voice_frames_bundled_total", "counter", "voice frames put into a tick's snapshots", voice_bundled.load());
  line(s, "embody_voice_frames_relayed_total", "counter", "voice records written to listeners (one per listener)",
       voice_relayed.load());
  line(s, "embody_voice_bytes_relayed_total", "counter", "voice packet bytes written to listeners", voice_relayed_bytes.load());
  line(s, "embody_voice_frames_unheard_total", "counter", "voice frames of rooms where no one has \"voice\"", voice_unheard.load());
  s << "# HELP embody_voice_frames_dropped_total voice frames dropped, by why (replaced: per listener)\n"
       "# TYPE embody_voice_frames_dropped_total counter\n"
    << "embody_voice_frames_dropped_total{reason=\"invalid\"} " << voice_dropped_invalid.load() << "\n"
    << "embody_voice_frames_dropped_total{reason=\"rate\"} " << voice_dropped_rate.load() << "\n"
    << "embody_voice_frames_dropped_total{reason=\"forbidden\"} " << voice_dropped_forbidden.load() << "\n"
    << "embody_voice_frames_dropped_total{reason=\"queue_full\"} " << voice_dropped_queue_full.load() << "\n"
    << "embody_voice_frames_dropped_total{reason=\"no_room\"} " << voice_dropped_no_room.load() << "\n"
    << "embody_voice_frames_dropped_total{reason=\"replaced\"} " << voice_dropped_replaced.load() << "\n";
  line(s, "embody_voice_bytes_dropped_total", "counter", "voice packet bytes dropped, for every reason above", voice_dropped_bytes.load());
  if (redis_up.load() >= 0) line(s, "embody_redis_up", "gauge", "1 when the cluster directory (Redis) answers", redis_up.load());
  line(s, "embody_redirects_total", "counter", "clients sent to the node that owns their room", redirects.load());
  line(s, "embody_tls", "gauge", "1 when this server speaks https and wss (--tls-cert), 0 for plain http and ws", tls.load());
  if (tls.load())
    line(s, "embody_tls_handshakes_failed_total", "counter", "connections dropped before their TLS handshake finished",
         tls_handshakes_failed.load());
  line(s, "embody_http_requests_total", "counter", "HTTP requests served", http_requests.load());
  line(s, "embody_http_connections", "gauge", "open connections that are not WebSockets (HTTP, upgrades, TLS handshakes)",
       http_connections.load());
  s << "# HELP embody_connections_refused_total connections closed at accept or refused at the upgrade, by the limit they passed\n"
       "# TYPE embody_connections_refused_total counter\n"
    << "embody_connections_refused_total{reason=\"max_http_connections\"} " << refused_http_cap.load() << "\n"
    << "embody_connections_refused_total{reason=\"max_handshakes_per_ip\"} " << refused_per_ip.load() << "\n"
    << "embody_connections_refused_total{reason=\"max_connections_per_ip\"} " << refused_ws_per_ip.load() << "\n";
  line(s, "embody_accept_errors_total", "counter", "failed accepts (out of file descriptors, ...); each backs off", accept_errors.load());
  s << "# HELP embody_errors_total protocol errors sent, by code\n# TYPE embody_errors_total counter\n";
  {
    std::lock_guard lock(errors_mutex_);
    for (const auto& [code, n] : errors_) s << "embody_errors_total{code=\"" << code << "\"} " << n << "\n";
  }
  line(s, "process_cpu_seconds_total", "counter", "user and system CPU time", process_cpu_seconds());
  line(s, "process_resident_memory_bytes", "gauge", "resident memory", static_cast<double>(process_resident_bytes()));
  return s.str();
}

}  // namespace embody::server
