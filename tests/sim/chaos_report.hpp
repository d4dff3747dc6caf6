// The chaos run's report: who ran (actors by kind), what they did (operations by kind), how long,
// which invariant checks were made, and every finding. JSON for machines, a few lines for people.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "chaos_book.hpp"
#include "chaos_options.hpp"

namespace embody::sim::chaos {

struct CheckTally {
  std::map<std::string, uint64_t> done;  // check kind -> times made ("metrics", "members", ...)
  uint64_t checkpoints = 0;
  double memory_start = 0, memory_end = 0;  // bytes, from /metrics; 0 = not read
  double run_s = 0;                         // the actors' time, start to everyone gone
  void add(const std::string& kind, uint64_t n = 1) { done[kind] += n; }
  uint64_t total() const;
};

nlohmann::json build_chaos_report(const ChaosOptions& options, const Book& book, const CheckTally& checks);
std::string chaos_summary(const nlohmann::json& report);

}  // namespace embody::sim::chaos
