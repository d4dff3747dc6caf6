#include <embody/avatar/humanoid.hpp>

namespace embody {
namespace {

constexpr std::array<std::string_view, kSlotCount> kNames = {
    "hips", "spine", "chest", "neck", "head",
    "leftShoulder", "leftUpperArm", "leftLowerArm", "leftHand",
    "rightShoulder", "rightUpperArm", "rightLowerArm", "rightHand",
    "leftUpperLeg", "leftLowerLeg", "leftFoot", "leftToes",
    "rightUpperLeg", "rightLowerLeg", "rightFoot", "rightToes",
    "leftThumb", "leftIndex", "leftMiddle", "leftRing", "leftLittle",
    "rightThumb", "rightIndex", "rightMiddle", "rightRing", "rightLittle",
};

}  // namespace

std::string_view slot_name(Slot s) { return kNames[index(s)]; }

std::optional<Slot> slot_from_name(std::string_view name) {
  for (size_t i = 0; i < kSlotCount; ++i)
    if (kNames[i] == name) return slot_at(i);
  return std::nullopt;
}

// The hands are optional: low-poly rigs end the arm at the forearm (the hand is modelled into its
// mesh); the IK then drives the forearm's tail (common/ik/rig.cpp).
bool is_required(Slot s) {
  switch (s) {
    case Slot::hips: case Slot::spine: case Slot::head:
    case Slot::leftUpperArm: case Slot::leftLowerArm:
    case Slot::rightUpperArm: case Slot::rightLowerArm:
    case Slot::leftUpperLeg: case Slot::leftLowerLeg: case Slot::leftFoot:
    case Slot::rightUpperLeg: case Slot::rightLowerLeg: case Slot::rightFoot:
      return true;
    default:
      return false;
  }
}

Slot mirror(Slot s) {
  std::string_view n = slot_name(s);
  std::string m;
  if (n.rfind("left", 0) == 0) m = "right" + std::string(n.substr(4));
  else if (n.rfind("right", 0) == 0) m = "left" + std::string(n.substr(5));
  else return s;
  return *slot_from_name(m);
}

std::vector<Slot> HumanoidMap::body_slots() const {
  std::vector<Slot> out;
  for (size_t i = 0; i < kBodySlotCount; ++i)
    if (nodes[i] >= 0) out.push_back(slot_at(i));
  return out;
}

}  // namespace embody
