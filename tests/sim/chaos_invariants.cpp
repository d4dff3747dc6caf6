#include "chaos_invariants.hpp"

#include <cmath>

namespace embody::sim::chaos {

namespace {

const std::string kRoomKey = "embody:room:";

std::string number(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) return std::to_string(static_cast<long long>(v));
  return std::to_string(v);
}

// A claim may be judged once its room has been left alone for 3 x the lease (and a little, for
// the renewal period that may have started just before).
bool old_enough(const std::string& room, const std::map<std::string, double>& last_touched, double now_s,
                uint32_t lease_ms) {
  auto it = last_touched.find(room);
  const double touched = it == last_touched.end() ? 0.0 : it->second;
  return now_s - touched >= 3.0 * lease_ms / 1000.0 + 0.5;
}

}  // namespace

std::string id_list(const std::set<uint32_t>& ids) {
  std::string out = "{";
  for (uint32_t id : ids) out += (out.size() > 1 ? ", " : "") + std::to_string(id);
  return out + "}";
}

std::vector<Mismatch> compare_gauges(const Truth& truth, const MetricValues& metrics) {
  std::vector<Mismatch> out;
  auto check = [&](const char* name, double expected) {
    const double got = metric(metrics, name, std::nan(""));
    if (std::isnan(got)) {
      out.push_back({"metrics", std::string(name) + " is missing from /metrics"});
    } else if (got != expected) {
      out.push_back({"metrics", std::string(name) + " is " + number(got) + ", the actors know of " + number(expected)});
    }
  };
  check("embody_connections", static_cast<double>(truth.connections));
  check("embody_users", static_cast<double>(truth.users));
  check("embody_rooms", static_cast<double>(truth.members.size()));
  return out;
}

std::vector<Mismatch> compare_members(const Truth& truth, double max_age_s) {
  std::vector<Mismatch> out;
  static const std::set<uint32_t> empty;
  for (const auto& o : truth.observers) {
    auto it = truth.members.find(o.room);
    const std::set<uint32_t>& want = it == truth.members.end() ? empty : it->second;
    const std::string who = "observer " + std::to_string(o.actor) + " (id " + std::to_string(o.id) + ", room " + o.room + ")";
    if (o.snapshot_age_s > max_age_s) {
      out.push_back({"members", who + ": no snapshot for " + number(std::round(o.snapshot_age_s * 10) / 10) + " s"});
    } else {
      const std::set<uint32_t> seen(o.snapshot_ids.begin(), o.snapshot_ids.end());
      if (seen.size() != o.snapshot_ids.size())
        out.push_back({"members", who + ": a snapshot lists an id twice"});
      if (seen != want) {
        std::set<uint32_t> extra, missing;
        for (uint32_t id : seen) if (!want.count(id)) extra.insert(id);
        for (uint32_t id : want) if (!seen.count(id)) missing.insert(id);
        out.push_back({"members", who + ": snapshot lists " + id_list(seen) + ", live members are " + id_list(want) +
                                      (extra.empty() ? "" : "; ghosts " + id_list(extra)) +
                                      (missing.empty() ? "" : "; missing " + id_list(missing))});
      }
    }
    if (o.peers != want)
      out.push_back({"peers", who + ": welcome/peer_joined/peer_left say " + id_list(o.peers) + ", live members are " +
                                  id_list(want)});
  }
  return out;
}

double memory_allowance(double start_bytes, double slack_mb) { return start_bytes * 1.25 + slack_mb * 1024 * 1024; }

std::optional<Mismatch> compare_memory(double start_bytes, double now_bytes, double slack_mb) {
  if (now_bytes <= memory_allowance(start_bytes, slack_mb)) return std::nullopt;
  return Mismatch{"memory", "resident memory " + number(std::round(now_bytes / 1048576.0)) + " MB after everyone left, " +
                                "start " + number(std::round(start_bytes / 1048576.0)) + " MB (allowed " +
                                number(std::round(memory_allowance(start_bytes, slack_mb) / 1048576.0)) + " MB)"};
}

std::vector<Mismatch> stale_claims(const std::vector<std::string>& keys, const Truth& truth,
                                   const std::map<std::string, double>& last_touched, double now_s, uint32_t lease_ms) {
  std::vector<Mismatch> out;
  for (const auto& key : keys) {
    if (key.rfind(kRoomKey, 0) != 0) continue;
    const std::string room = key.substr(kRoomKey.size());
    if (truth.members.count(room) || !old_enough(room, last_touched, now_s, lease_ms)) continue;
    out.push_back({"redis", "Redis still holds " + key + " for a room with no users, " +
                                number(3.0 * lease_ms / 1000.0) + " s (3x the lease) after it was last used"});
  }
  return out;
}

}  // namespace embody::sim::chaos
