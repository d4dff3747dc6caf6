// Per-avatar IK precomputation: everything the solver needs that depends only on the rig's rest
// pose. Built once per avatar file (it allocates), then shared read-only by every user of it.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "humanoid.hpp"
#include "math.hpp"
#include "skeleton.hpp"

namespace embody {

// The body frame ("canonical" space) used throughout the solver: +Y up, -Z forward (the way an
// unrotated WebXR viewer looks), +X the avatar's right. Rest positions below are in that frame,
// in the model's own units (every wrapper node's scale applied), relative to the model origin.
class IkRig {
 public:
  // Never throws; a map that is not a humanoid (or lacks a required slot) gives valid() == false.
  IkRig(const Skeleton& skeleton, const HumanoidMap& map);

  bool valid() const { return valid_; }
  const std::string& error() const { return error_; }

  bool has(Slot s) const { return node_[index(s)] >= 0; }
  int node(Slot s) const { return node_[index(s)]; }
  // Nearest ancestor that is a present body slot, -1 for the top one (normally hips).
  int parent_slot(Slot s) const { return parent_slot_[index(s)]; }

  // Model -> body frame (rotation only): root_rotation = yaw * align().
  const quat& align() const { return align_; }
  // Rest world position of a slot's joint in the body frame (model units).
  const vec3& rest_position(Slot s) const { return rest_pos_[index(s)]; }
  // Rest world rotation of a slot's node in the body frame (its proper-rotation part).
  const quat& rest_rotation(Slot s) const { return rest_rot_[index(s)]; }
  float floor_height() const { return floor_y_; }     // body-frame y of the model's floor
  float eye_height() const { return eye_height_; }    // eyes above the floor, model units
  // Eyes relative to the head joint, body frame, model units (rest pose).
  const vec3& eye_offset() const { return eye_offset_; }
  float upper_arm_length(int side) const { return arm_a_[side]; }   // side 0 left, 1 right
  float forearm_length(int side) const { return arm_b_[side]; }
  float thigh_length(int side) const { return leg_a_[side]; }
  float shin_length(int side) const { return leg_b_[side]; }
  // Controller frame of the rest hand in the body frame: -Z along the fingers, +Y toward the
  // thumb, +X = Y x Z. A controller reporting this rotation holds the hand as in the rest pose.
  const quat& hand_frame(int side) const { return hand_frame_[side]; }

  // ---- internals the solver reads (public for the solver files; not a stable API) ----
  std::array<int, kBodySlotCount> node_{};
  std::array<int, kBodySlotCount> parent_slot_{};
  std::array<vec3, kBodySlotCount> rest_pos_{};        // body frame
  std::array<quat, kBodySlotCount> rest_rot_{};        // body frame, proper rotation part
  std::array<quat, kBodySlotCount> parent_rot_{};      // rest world rotation of the glTF parent
  std::array<uint8_t, kBodySlotCount> parent_reflect_{};  // the glTF parent's world flips X
  std::array<uint8_t, kBodySlotCount> parent_is_slot_{};  // the glTF parent is the parent slot's node
  std::array<quat, kBodySlotCount> rest_local_rot_{};  // the node's own rest rotation
  // Rest vector from the slot to the next slot down its chain (body frame), 0 for ends.
  std::array<vec3, kBodySlotCount> bone_{};
  mat4 hips_parent_inverse_{1.0f};                     // inverse rest world of the hips' parent
  quat align_{1, 0, 0, 0};
  float floor_y_ = 0.0f;
  float eye_height_ = 1.6f;
  vec3 eye_offset_{0.0f};
  float torso_length_ = 0.5f;                          // hips -> neck base (or head) at rest
  std::array<float, 2> arm_a_{}, arm_b_{}, leg_a_{}, leg_b_{};
  std::array<quat, 2> hand_frame_{};
  std::array<vec3, 2> elbow_hinge_{};                  // rest elbow bend axis, body frame
  std::array<vec3, 2> knee_hinge_{};
  // Unit rest bone directions, and whether each limb's rest bones lie in its hinge's plane (the
  // lower bone then follows the upper by a turn about the hinge).
  std::array<vec3, kBodySlotCount> bone_dir_{};
  std::array<uint8_t, 2> arm_planar_{}, leg_planar_{};
  std::array<float, 2> ankle_height_{};                // rest foot joint above the floor
  std::array<vec3, 2> stance_{};                       // standing foot joint relative to hips (xz)
  float hips_stand_ = 1.0f;                            // standing hips height above the floor
  bool valid_ = false;
  std::string error_;
};

}  // namespace embody
