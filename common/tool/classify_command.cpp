// `embody-avatar classify [--strategy seed|full] [--json | --explain] FILE...`: which bone is which slot.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include <embody/eval/seed_classifier.hpp>
#include "commands.hpp"
#include <embody/avatar/gltf_loader.hpp>
#include <embody/recognize/explain.hpp>

namespace embody::tool {
namespace {

nlohmann::json vec_json(const vec3& v) { return {v.x, v.y, v.z}; }

// The facing votes and side confidences (HumanoidMap::sides).
nlohmann::json sides_json(const SideEvidence& s) {
  nlohmann::json votes = nlohmann::json::array();
  for (const auto& v : s.votes) votes.push_back({{"cue", v.cue}, {"weight", v.weight}, {"agrees", v.agrees}});
  return {{"confidence", s.confidence}, {"arms", s.arms}, {"legs", s.legs}, {"facing_from", s.facing_from},
          {"low_confidence", s.low_confidence}, {"votes", votes}};
}

nlohmann::json map_json(const std::string& file, const Skeleton& sk, const HumanoidMap& m) {
  nlohmann::json bones = nlohmann::json::object();
  for (size_t i = 0; i < kSlotCount; ++i) {
    int n = m.nodes[i];
    if (n < 0) continue;
    const SlotEvidence& e = m.evidence[i];
    bones[std::string(slot_name(slot_at(i)))] = {{"name", sk.nodes[n].name}, {"node", n}, {"confidence", e.confidence},
                                                 {"chose", e.chose}, {"disagreed", e.disagreed}};
  }
  return {{"file", file},
          {"humanoid", m.humanoid},
          {"reason", m.reason},
          {"strategy", m.strategy},
          {"bones", bones},
          {"forward", vec_json(m.forward)},
          {"up", vec_json(m.up)},
          {"names_mirrored", m.names_mirrored},
          {"pose", m.pose},
          {"size_bytes", sk.size_bytes},
          {"sides", sides_json(m.sides)},
          {"not_found", m.not_found},
          {"warnings", m.warnings}};
}

void print_table(const std::string& file, const Skeleton& sk, const HumanoidMap& m) {
  std::printf("%s: %s (%s)", file.c_str(), m.humanoid ? "humanoid" : "not humanoid", m.strategy.c_str());
  if (!m.humanoid) std::printf(": %s", m.reason.c_str());
  std::printf("\n");
  if (m.humanoid) {
    std::printf("  up (%.2f, %.2f, %.2f)  forward (%.2f, %.2f, %.2f)  pose %s  names_mirrored %s  %zu bytes\n",
                m.up.x, m.up.y, m.up.z, m.forward.x, m.forward.y, m.forward.z, m.pose.c_str(),
                m.names_mirrored ? "yes" : "no", sk.size_bytes);
    for (size_t i = 0; i < kSlotCount; ++i) {
      int n = m.nodes[i];
      std::string slot(slot_name(slot_at(i)));
      if (n < 0) std::printf("  %-14s -\n", slot.c_str());
      else std::printf("  %-14s [%d] %s\n", slot.c_str(), n, sk.nodes[n].name.c_str());
    }
  }
  for (const auto& w : m.warnings) std::printf("  warning: %s\n", w.c_str());
}

}  // namespace

int classify_command(const Args& args) {
  bool json = false, explain = false;
  Strategy strategy = Strategy::full;
  std::vector<std::string> files;
  for (size_t i = 0; i < args.size(); ++i) {
    const auto& a = args[i];
    if (a == "--json") {
      json = true;
    } else if (a == "--explain") {
      explain = true;
    } else if (a == "--strategy" || a.rfind("--strategy=", 0) == 0) {
      std::string v = a == "--strategy" ? (i + 1 < args.size() ? args[++i] : "") : a.substr(11);
      if (v == "seed") strategy = Strategy::seed;
      else if (v == "full") strategy = Strategy::full;
      else {
        std::fprintf(stderr, "embody-avatar classify: --strategy takes seed or full, not '%s'\n", v.c_str());
        return 2;
      }
    } else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "embody-avatar classify: unknown option '%s'\n", a.c_str());
      return 2;
    } else {
      files.push_back(a);
    }
  }
  if (files.empty() || (json && explain)) {
    std::fputs("usage: embody-avatar classify [--strategy seed|full] [--json | --explain] FILE...\n", stderr);
    return 2;
  }
  int status = 0;
  nlohmann::json all = nlohmann::json::array();
  for (const auto& f : files) {
    try {
      Skeleton sk = load_skeleton(f);
      HumanoidMap m = classify(sk, strategy);
      if (json) all.push_back(map_json(f, sk, m));
      else if (explain) std::fputs(explain_classification(f, sk, m).c_str(), stdout);
      else print_table(f, sk, m);
    } catch (const AvatarLoadError& e) {
      status = 1;
      std::fprintf(stderr, "%s\n", e.what());
      if (json)
        all.push_back({{"file", f}, {"humanoid", false}, {"reason", e.what()}, {"error", e.what()},
                       {"strategy", strategy == Strategy::seed ? "seed" : "full"}, {"bones", nlohmann::json::object()},
                       {"warnings", nlohmann::json::array()}});
    }
  }
  if (json) std::cout << all.dump(2) << "\n";
  return status;
}

}  // namespace embody::tool
