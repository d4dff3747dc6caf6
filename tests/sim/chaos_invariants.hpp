// What the chaos mode compares, as pure functions of what the actors know (Truth) and what the
// server says (its /metrics, its snapshots as the observers saw them, its Redis claims). Each
// returns the mismatches, worded as findings; empty means the invariant holds.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "metrics_scrape.hpp"

namespace embody::sim::chaos {

// An observer (well_behaved or room_changer actor) as it stands: its room, its id, the ids in the
// latest snapshot it decoded, and the members its welcome/peer_joined/peer_left say are there.
struct ObserverView {
  size_t actor = 0;
  std::string room;
  uint32_t id = 0;
  std::vector<uint32_t> snapshot_ids;  // as decoded (duplicates kept: they are a finding)
  std::set<uint32_t> peers;            // including itself
  double snapshot_age_s = 1e9;         // since that snapshot arrived
};

// What the actors know is connected, at a quiescent moment.
struct Truth {
  int64_t connections = 0;                           // open WebSockets of this server
  int64_t users = 0;                                 // welcomed and in a room
  std::map<std::string, std::set<uint32_t>> members; // room -> ids (rooms with at least one user)
  std::vector<ObserverView> observers;
};

struct Mismatch {
  std::string kind;         // "metrics", "members", "peers", "memory", "redis"
  std::string description;
};

// embody_connections, embody_users, embody_rooms against the truth.
std::vector<Mismatch> compare_gauges(const Truth& truth, const MetricValues& metrics);

// Every observer's latest snapshot and peer list against its room's members. A snapshot older
// than `max_age_s` is itself a mismatch (the room stopped sending).
std::vector<Mismatch> compare_members(const Truth& truth, double max_age_s);

// Memory after everyone left: at most start * 1.25 + slack (16 MB unless a sanitizer build says).
std::optional<Mismatch> compare_memory(double start_bytes, double now_bytes, double slack_mb = 16.0);
double memory_allowance(double start_bytes, double slack_mb = 16.0);

// Claims (embody:room:<name> keys) for rooms that have no users although nobody touched them for
// 3 x the lease. `last_touched` holds seconds since the run's start per room; rooms not in it
// count as touched at 0. `now_s` is seconds since the start.
std::vector<Mismatch> stale_claims(const std::vector<std::string>& keys, const Truth& truth,
                                   const std::map<std::string, double>& last_touched, double now_s, uint32_t lease_ms);

// "{3, 7}" for messages.
std::string id_list(const std::set<uint32_t>& ids);

}  // namespace embody::sim::chaos
