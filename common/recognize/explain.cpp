#include <embody/recognize/explain.hpp>

#include <cstdio>

namespace embody {
namespace {

std::string fixed(float v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%.2f", double(v));
  return buf;
}

std::string facing_lines(const HumanoidMap& m) {
  const SideEvidence& s = m.sides;
  std::string out = "  facing from " + s.facing_from + ", confidence " + fixed(s.confidence) + " (arms " +
                    fixed(s.arms) + ", legs " + fixed(s.legs) + ")" + (s.low_confidence ? ", LOW: cues disagree" : "") + "\n";
  if (s.votes.empty()) out += "    no facing cue showed: +Z of the file was assumed\n";
  for (const FacingVote& v : s.votes)
    out += "    vote " + v.cue + " (weight " + fixed(v.weight) + "): " + (v.agrees ? "agrees" : "DISAGREES") + "\n";
  return out;
}

std::string slot_lines(const Skeleton& sk, const HumanoidMap& m) {
  std::string out;
  for (size_t i = 0; i < kSlotCount; ++i) {
    const int n = m.nodes[i];
    if (n < 0) continue;
    const SlotEvidence& e = m.evidence[i];
    out += "  " + std::string(slot_name(slot_at(i))) + " = '" + sk.nodes[n].name + "' [" + std::to_string(n) +
           "], confidence " + fixed(e.confidence) + "\n";
    for (const auto& c : e.chose) out += "    + " + c + "\n";
    for (const auto& c : e.disagreed) out += "    - " + c + "\n";
  }
  return out;
}

}  // namespace

std::string explain_classification(const std::string& file, const Skeleton& sk, const HumanoidMap& m) {
  std::string out = file + ": " + (m.humanoid ? "humanoid" : "not humanoid: " + m.reason) + "\n";
  if (m.humanoid) out += facing_lines(m) + slot_lines(sk, m);
  for (const auto& w : m.not_found) out += "  not found: " + w + "\n";
  for (const auto& w : m.warnings) out += "  warning: " + w + "\n";
  return out;
}

}  // namespace embody
