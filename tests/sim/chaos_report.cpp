#include "chaos_report.hpp"

#include <cmath>
#include <sstream>

namespace embody::sim::chaos {

uint64_t CheckTally::total() const {
  uint64_t n = 0;
  for (const auto& [k, v] : done) n += v;
  return n;
}

nlohmann::json build_chaos_report(const ChaosOptions& options, const Book& book, const CheckTally& checks) {
  nlohmann::json actors = nlohmann::json::object();
  for (ActorKind k : book.kinds()) actors[std::string(kind_name(k))] = actors.value(std::string(kind_name(k)), 0) + 1;
  nlohmann::json ops = nlohmann::json::object();
  const auto counts = book.ops();
  uint64_t total_ops = 0;
  for (size_t i = 0; i < kOps; ++i) {
    ops[std::string(op_name(static_cast<Op>(i)))] = counts[i];
    total_ops += counts[i];
  }
  nlohmann::json findings = nlohmann::json::array();
  for (const auto& f : book.findings())
    findings.push_back({{"kind", f.kind}, {"description", f.description}, {"at_s", std::round(f.at_s * 10) / 10}});
  nlohmann::json check_json = checks.done;
  check_json["total"] = checks.total();
  return {{"mode", "chaos"},
          {"server", options.url.text()},
          {"seed", options.seed},
          {"seconds", options.seconds},
          {"minutes", std::round(checks.run_s / 60.0 * 100) / 100},
          {"users", book.kinds().size()},
          {"actors", actors},
          {"operations", ops},
          {"operations_total", total_ops},
          {"checkpoints", checks.checkpoints},
          {"checks", check_json},
          {"memory_mb", {{"start", std::round(checks.memory_start / 1048576.0 * 10) / 10},
                         {"end", std::round(checks.memory_end / 1048576.0 * 10) / 10}}},
          {"redis", options.redis ? nlohmann::json(options.redis->host + ":" + std::to_string(options.redis->port))
                                  : nlohmann::json(nullptr)},
          {"findings_count", book.finding_count()},
          {"findings", findings}};
}

std::string chaos_summary(const nlohmann::json& r) {
  std::ostringstream out;
  out << "[chaos] " << r["users"] << " actors, " << r["minutes"] << " min, " << r["operations_total"]
      << " operations, " << r["checkpoints"] << " checkpoints, " << r["checks"]["total"] << " checks, "
      << r["findings_count"] << " findings\n";
  size_t shown = 0;
  for (const auto& f : r["findings"]) {
    if (++shown > 30) {
      out << "[chaos]   ... (" << r["findings_count"].get<uint64_t>() - 30 << " more in the report)\n";
      break;
    }
    out << "[chaos]   " << f["at_s"] << "s " << f["kind"].get<std::string>() << ": " << f["description"].get<std::string>()
        << "\n";
  }
  return out.str();
}

}  // namespace embody::sim::chaos
