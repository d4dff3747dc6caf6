#include <embody/recognize/evidence.hpp>

#include <algorithm>
#include <vector>

namespace embody::detail {
namespace {

// The name parts that say a slot (empty for none).
std::vector<BonePart> parts_of(Slot s) {
  switch (index(s) != index(mirror(s)) && slot_name(s).rfind("right", 0) == 0 ? mirror(s) : s) {
    case Slot::hips: return {BonePart::hips, BonePart::root};
    case Slot::spine: return {BonePart::spine, BonePart::chest};
    case Slot::chest: return {BonePart::chest, BonePart::spine};
    case Slot::neck: return {BonePart::neck};
    case Slot::head: return {BonePart::head};
    case Slot::leftShoulder: return {BonePart::shoulder};
    case Slot::leftUpperArm: return {BonePart::upper_arm};
    case Slot::leftLowerArm: return {BonePart::lower_arm};
    case Slot::leftHand: return {BonePart::hand};
    case Slot::leftUpperLeg: return {BonePart::thigh, BonePart::leg};
    case Slot::leftLowerLeg: return {BonePart::calf, BonePart::leg};
    case Slot::leftFoot: return {BonePart::foot};
    case Slot::leftToes: return {BonePart::toes, BonePart::foot};
    case Slot::leftThumb: return {BonePart::thumb, BonePart::finger};
    case Slot::leftIndex: return {BonePart::index, BonePart::finger};
    case Slot::leftMiddle: return {BonePart::middle, BonePart::finger};
    case Slot::leftRing: return {BonePart::ring, BonePart::finger};
    case Slot::leftLittle: return {BonePart::little, BonePart::finger};
    default: return {};
  }
}

// Which side a slot is on: 0 left, 1 right, -1 centre.
int side_of(Slot s) {
  if (mirror(s) == s) return -1;
  return slot_name(s).rfind("left", 0) == 0 ? 0 : 1;
}

bool is_arm(Slot s) {
  size_t i = index(s);
  return (i >= index(Slot::leftShoulder) && i <= index(Slot::rightHand)) || i >= index(Slot::leftThumb);
}

void weigh_name(const RigGraph& g, HumanoidMap& m, Slot s, int n) {
  const BoneName& name = g.names[n];
  const std::vector<BonePart> parts = parts_of(s);
  if (name.part != BonePart::unknown) {
    const std::string says = "name: " + bone(g, n) + " says " + std::string(bone_part_name(name.part));
    if (std::find(parts.begin(), parts.end(), name.part) != parts.end()) chose(m, s, says);
    else disagreed(m, s, says);
  }
  const int side = side_of(s);
  if (side < 0 || name.side == NameSide::none) return;
  const bool says_left = name.side == NameSide::left;
  if (says_left == (side == 0)) chose(m, s, std::string("name: says ") + (says_left ? "left" : "right"));
  else disagreed(m, s, std::string("name: says ") + (says_left ? "left" : "right") + ", the anatomical side is not");
}

bool has_kind(const std::vector<std::string>& cues, const char* kind) {
  return std::any_of(cues.begin(), cues.end(), [&](const std::string& c) { return c.rfind(kind, 0) == 0; });
}

}  // namespace

void chose(HumanoidMap& m, Slot s, std::string cue) { m.evidence[index(s)].chose.push_back(std::move(cue)); }
void disagreed(HumanoidMap& m, Slot s, std::string cue) { m.evidence[index(s)].disagreed.push_back(std::move(cue)); }
void looked_for(HumanoidMap& m, std::string what) { m.not_found.push_back(std::move(what)); }

std::string bone(const RigGraph& g, int n) {
  if (n < 0) return "(none)";
  return "'" + g.sk.nodes[n].name + "' [" + std::to_string(n) + "]";
}

// Confidence: a name that agrees counts most, then the bone's place in its chain, then geometry;
// each disagreeing cue takes some away. A side slot's is scaled by how sure its group's side is.
void weigh_evidence(const RigGraph& g, HumanoidMap& m) {
  for (size_t i = 0; i < kSlotCount; ++i) {
    Slot s = slot_at(i);
    SlotEvidence& e = m.evidence[i];
    if (m.nodes[i] < 0) {
      e = SlotEvidence{};
      continue;
    }
    weigh_name(g, m, s, m.nodes[i]);
    float c = 0.45f * has_kind(e.chose, "name") + 0.35f * has_kind(e.chose, "chain") +
              0.3f * has_kind(e.chose, "geometry") - 0.3f * float(e.disagreed.size());
    c = std::clamp(c, 0.0f, 1.0f);
    if (side_of(s) >= 0) c *= 0.5f + 0.5f * (is_arm(s) ? m.sides.arms : m.sides.legs);
    e.confidence = c;
  }
}

}  // namespace embody::detail
