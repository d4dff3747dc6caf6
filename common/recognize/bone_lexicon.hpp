// Bone-name lexicon: turns an exporter's bone name into canonical words, a side and a body part.
// Pure string work, no skeleton: the classifier combines it with structure and geometry.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace embody {

enum class NameSide { none, left, right };

// What a bone name says it is. `any_*` words are ambiguous and resolved by chain order.
enum class BonePart {
  unknown,
  root,        // root, center, armature: a candidate for hips only by structure
  hips,        // hips, pelvis (no side)
  hip_bone,    // a hip bone with a side between pelvis and thigh (LHipJoint): no slot
  spine,       // spine, abdomen, waist, lower back, torso, body, upper body
  chest,       // chest, upper chest, spine top
  neck,
  head,
  shoulder,    // clavicle, collar, shoulder
  upper_arm,   // upper arm, arm, bicep-less "arm"
  lower_arm,   // forearm, lower arm, elbow
  hand,        // hand, wrist, palm, fist
  thigh,       // thigh, up leg, upper leg
  leg,         // "leg": thigh (C4D, UE mannequin) or calf (Mixamo LeftLeg); chain order decides
  calf,        // calf, shin, lower leg, knee
  foot,        // foot, ankle; "foot" after an ankle is the toes (chain order decides)
  toes,        // toe, toes, toe base, ball
  thumb, index, middle, ring, little,
  finger,      // a finger of unknown kind ("Finger2", "dedo")
};

// Why a bone is never a slot, whatever its place in the tree.
enum class BoneRole {
  body,        // may be a slot
  end,         // end, nub, tip, top, leaf markers
  twist,       // twist, roll, sub, hojo (補助) helpers of a limb
  helper,      // helper, aux, corrective, muscle bones (bicep, pectoral, ...), duplicates
  control,     // IK targets, poles, goals, controls, MCH
  socket,      // sockets, attachments, weapon/prop slots
  accessory,   // hair, skirt, tail, breast, cape, ears, weapons: chains that are not limbs
  face,        // eyes, jaw, tongue, brows: belong to the head, never a slot
};

struct BoneName {
  std::vector<std::string> words;  // canonical lower-case words, prefixes and suffixes dropped
  NameSide side = NameSide::none;
  BonePart part = BonePart::unknown;
  BoneRole role = BoneRole::body;
  int number = -1;                 // the first number after the part word (Spine1 -> 1, Finger0 -> 0)
  bool says_nothing = false;       // empty, numbered ("Bone.012"), a UUID: no information at all
  bool metacarpal = false;         // a palm bone of a finger ("Index_Metacarpal_L", "ring_meta", "lCarpal1")
};

// Never throws; any byte string is accepted (invalid UTF-8 is dropped byte by byte).
BoneName analyze_bone_name(std::string_view name);

// The words of a name before part/side analysis (exposed for tests and `classify` diagnostics).
std::vector<std::string> split_bone_name(std::string_view name);

std::string_view bone_part_name(BonePart p);

}  // namespace embody
