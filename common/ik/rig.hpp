// Per-avatar IK precomputation: everything the solver needs that depends only on the rig's rest
// pose, as plain data. build_ik_rig() measures it once per avatar file (it allocates), in small
// steps (common/ik/rig.cpp: take the slots' nodes, align the body frame, measure the rest pose, link the
// chains, find the floor and the eyes, derive the hand frames, hinges and stance); the result is
// shared read-only by every user of that avatar. The solver files (common/ik/solver.cpp, common/eval/baseline_solver.cpp,
// common/ik/output.cpp, common/ik/work_pose.hpp) read the fields directly; other code reads them through the
// accessors at the end.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/math.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

// The body frame ("canonical" space) used throughout the solver: +Y up, -Z forward (the way an
// unrotated WebXR viewer looks), +X the avatar's right. Rest positions and rotations below are in
// that frame, in the model's own units (every wrapper node's scale applied), relative to the
// model origin.

namespace detail {
template <class T>
std::array<T, kBodySlotCount> per_body_slot(const T& value) {
  std::array<T, kBodySlotCount> a;
  a.fill(value);
  return a;
}
}  // namespace detail

// What the rig knows per body slot, indexed by index(Slot) (arrays side by side: the solver walks
// one field over every slot).
struct RigSlots {
  std::array<int, kBodySlotCount> node = detail::per_body_slot(-1);    // glTF node, -1 when absent
  // Nearest ancestor that is a present body slot, -1 for the top one (normally hips).
  std::array<int, kBodySlotCount> parent = detail::per_body_slot(-1);
  std::array<vec3, kBodySlotCount> rest_pos{};                 // rest world position of the joint
  std::array<quat, kBodySlotCount> rest_rot = detail::per_body_slot(quat(1, 0, 0, 0));    // rest world rotation (proper part)
  std::array<quat, kBodySlotCount> rest_local_rot = detail::per_body_slot(quat(1, 0, 0, 0));  // the node's own rest rotation
  std::array<quat, kBodySlotCount> parent_rot = detail::per_body_slot(quat(1, 0, 0, 0));  // rest world rotation of the glTF parent
  std::array<uint8_t, kBodySlotCount> parent_reflect{};        // the glTF parent's world flips X
  std::array<uint8_t, kBodySlotCount> parent_is_slot{};        // the glTF parent is the parent slot's node
  // Rest vector from the slot to the next present slot down its chain, 0 at chain ends; the
  // head's runs to the eyes (RigBody::eye_offset).
  std::array<vec3, kBodySlotCount> bone{};
  std::array<vec3, kBodySlotCount> bone_dir{};                 // `bone` normalised, 0 where it is 0
};

// What the rig knows per side of the body: sides[0] is the left, sides[1] the right.
struct RigSide {
  float upper_arm = 0.0f, forearm = 0.0f;     // bone lengths, shoulder joint -> elbow -> wrist
  float thigh = 0.0f, shin = 0.0f;            // hip joint -> knee -> ankle
  // Controller frame of the rest hand: -Z along the fingers, +Y toward the thumb, +X = Y x Z. A
  // controller reporting this rotation holds the hand as in the rest pose.
  quat hand_frame{1, 0, 0, 0};
  vec3 elbow_hinge{0.0f};                     // rest elbow bend axis
  vec3 knee_hinge{0.0f};                      // rest knee bend axis
  // The limb's rest bones lie in its hinge's plane: the lower bone then follows the upper by a
  // turn about the hinge.
  bool arm_planar = false, leg_planar = false;
  float ankle_height = 0.0f;                  // rest foot joint above the floor
  vec3 stance{0.0f};                          // standing foot joint relative to the hips (xz)
  // An arm without a hand bone (the hand slot absent): the wrist the IK drives, the forearm's
  // tail, in the forearm node's own rest frame (model units; place_missing_wrists in rig.cpp).
  vec3 wrist_in_forearm{0.0f};
};

// Whole-body measures.
struct RigBody {
  quat align{1, 0, 0, 0};                     // model -> body frame (rotation only)
  mat4 hips_parent_inverse{1.0f};             // inverse rest world of the hips' glTF parent
  float floor_y = 0.0f;                       // body-frame y of the model's floor
  float eye_height = 1.6f;                    // eyes above the floor
  vec3 eye_offset{0.0f};                      // eyes relative to the head joint (rest pose)
  float torso_length = 0.5f;                  // hips -> neck base (or head) at rest
  float hips_stand = 1.0f;                    // standing hips height above the floor
};

struct IkRig {
  RigSlots slots;
  std::array<RigSide, 2> sides{};
  RigBody body;
  bool usable = false;                        // every step succeeded: the solver may use the rig
  std::string failure;                        // why not, when it is not usable

  IkRig() = default;
  // build_ik_rig(skeleton, map).
  IkRig(const Skeleton& skeleton, const HumanoidMap& map);

  // ---- accessors for code outside the solver ----
  bool valid() const { return usable; }
  const std::string& error() const { return failure; }
  bool has(Slot s) const { return slots.node[index(s)] >= 0; }
  int node(Slot s) const { return slots.node[index(s)]; }
  int parent_slot(Slot s) const { return slots.parent[index(s)]; }
  // Model -> body frame (rotation only): root_rotation = yaw * align().
  const quat& align() const { return body.align; }
  const vec3& rest_position(Slot s) const { return slots.rest_pos[index(s)]; }
  const quat& rest_rotation(Slot s) const { return slots.rest_rot[index(s)]; }
  float floor_height() const { return body.floor_y; }
  float eye_height() const { return body.eye_height; }
  const vec3& eye_offset() const { return body.eye_offset; }
  float upper_arm_length(int side) const { return sides[side].upper_arm; }   // side 0 left, 1 right
  float forearm_length(int side) const { return sides[side].forearm; }
  float thigh_length(int side) const { return sides[side].thigh; }
  float shin_length(int side) const { return sides[side].shin; }
  const quat& hand_frame(int side) const { return sides[side].hand_frame; }
};

// Never throws; a map that is not a humanoid (or lacks a required slot, or whose rest pose is
// degenerate) gives usable == false and says why in `failure`.
IkRig build_ik_rig(const Skeleton& skeleton, const HumanoidMap& map);

}  // namespace embody
