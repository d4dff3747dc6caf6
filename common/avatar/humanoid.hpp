// Humanoid slots (VRM-style names, canonical order) and the map from slots to an avatar's nodes.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <embody/avatar/math.hpp>

namespace embody {

// The 21 body slots in the canonical wire order, then the first bone of each finger.
enum class Slot : uint8_t {
  hips, spine, chest, neck, head,
  leftShoulder, leftUpperArm, leftLowerArm, leftHand,
  rightShoulder, rightUpperArm, rightLowerArm, rightHand,
  leftUpperLeg, leftLowerLeg, leftFoot, leftToes,
  rightUpperLeg, rightLowerLeg, rightFoot, rightToes,
  leftThumb, leftIndex, leftMiddle, leftRing, leftLittle,
  rightThumb, rightIndex, rightMiddle, rightRing, rightLittle,
};

inline constexpr size_t kBodySlotCount = 21;
inline constexpr size_t kSlotCount = 31;
static_assert(static_cast<size_t>(Slot::rightToes) + 1 == kBodySlotCount, "the body slots come first");
static_assert(static_cast<size_t>(Slot::rightLittle) + 1 == kSlotCount, "every slot is counted");

std::string_view slot_name(Slot s);
std::optional<Slot> slot_from_name(std::string_view name);
inline constexpr size_t index(Slot s) { return static_cast<size_t>(s); }
inline constexpr Slot slot_at(size_t i) { return static_cast<Slot>(i); }

// Required for a humanoid (a map without one is refused; the IK needs them all): hips, spine,
// head, both arms and hands, both legs and feet.
bool is_required(Slot s);
// The same slot on the other side (leftHand <-> rightHand); the slot itself for centre slots.
Slot mirror(Slot s);

// The slot on `side` (0 left, 1 right) for a left-side slot: leftUpperArm, 1 -> rightUpperArm.
// In the canonical order each right body chain follows its left one four slots on (shoulder,
// upper arm, forearm, hand; thigh, shin, foot, toes), the right fingers five on.
inline constexpr Slot side_slot(Slot left, int side) {
  if (side == 0) return left;
  return slot_at(index(left) + (index(left) >= index(Slot::leftThumb) ? 5 : 4));
}
// index(side_slot(left, side)): where the per-slot arrays keep that side's slot.
inline constexpr size_t side_index(Slot left, int side) { return index(side_slot(left, side)); }
static_assert(side_slot(Slot::leftShoulder, 1) == Slot::rightShoulder && side_slot(Slot::leftHand, 1) == Slot::rightHand);
static_assert(side_slot(Slot::leftUpperLeg, 1) == Slot::rightUpperLeg && side_slot(Slot::leftToes, 1) == Slot::rightToes);
static_assert(side_slot(Slot::leftThumb, 1) == Slot::rightThumb && side_slot(Slot::leftLittle, 1) == Slot::rightLittle);

// One cue's say on which way the body faces, hence which side is its left (body_geometry.cpp).
struct FacingVote {
  std::string cue;       // "toes", "face", "knees", "elbows", "thumbs", "mesh" or "names"
  float weight = 0.0f;   // the cue's weight times how clearly it shows (1 and more: a strong cue)
  bool agrees = true;    // it points the way the body was found to face
};

// How sure the anatomical sides are: the facing cues' votes, and per limb group how clearly the
// left limb lies on the left of that facing.
struct SideEvidence {
  float confidence = 0.0f;       // 0..1 for the facing (0: no cue, +Z of the file was assumed)
  float arms = 0.0f, legs = 0.0f;  // 0..1 per limb group
  std::string facing_from;       // the strongest cue that agrees ("default" when none)
  bool low_confidence = false;   // a strong cue disagreed (a warning names it)
  std::vector<FacingVote> votes;
};

// Why a slot holds its bone: what chose it ("name: ...", "chain: ...", "geometry: ...") and what
// disagreed. Cheap strings, written once per classification.
struct SlotEvidence {
  float confidence = 0.0f;  // 0..1; 0 for an empty slot
  std::vector<std::string> chose;
  std::vector<std::string> disagreed;
};

// What the classifier found, once per avatar file.
struct HumanoidMap {
  bool humanoid = false;
  std::string reason;                        // why it is not a humanoid (names what is missing)
  std::string strategy;                      // "seed" or "full"
  std::array<int, kSlotCount> nodes;         // glTF node index per slot, -1 absent
  vec3 forward{0, 0, 1};                     // the avatar's facing in world space (rest pose)
  vec3 up{0, 1, 0};                          // hips -> head in world space
  bool names_mirrored = false;               // names say "left" on the anatomical right
  std::string pose;                          // "T", "A" or "other" (rest-pose arms and legs)
  size_t size_bytes = 0;                     // the file's size (over 10 MB warns: add_file_warnings, common/recognize/classifier.cpp)
  std::vector<std::string> warnings;
  std::array<SlotEvidence, kSlotCount> evidence;  // per slot, in slot order
  SideEvidence sides;
  std::vector<std::string> not_found;  // what was looked for and where (missing optional slots, a refusal)

  HumanoidMap() { nodes.fill(-1); }
  int node(Slot s) const { return nodes[index(s)]; }
  bool has(Slot s) const { return nodes[index(s)] >= 0; }
  // The present body slots (not fingers) in canonical order: what a snapshot carries.
  std::vector<Slot> body_slots() const;
};

}  // namespace embody
