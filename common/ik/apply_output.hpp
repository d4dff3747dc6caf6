// Poses a Skeleton with an IkOutput the way a client does (protocol/PROTOCOL.md 4.2, "Placing the
// avatar", and the arm stretch of the hands extension): the placement above the scene roots, rest
// TRS everywhere except the slots' rotations, the hips translation and the stretched arms' lower
// nodes (arm_stretch_factors). For evaluation and tests, not for the tick path (it writes into a
// caller-owned vector).
#pragma once

#include <vector>

#include <embody/ik/rig.hpp>
#include <embody/ik/solver.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

// World matrix of every node of `skeleton` in room space; `world` is resized to the node count.
void apply_ik_output(const Skeleton& skeleton, const IkRig& rig, const IkOutput& out, std::vector<mat4>& world);

// Where the posed wrist is in `world` (apply_ik_output's): the hand node, else, for an arm that
// ends at its forearm, the forearm's tail the IK drove (lengthened by that arm's stretch).
vec3 wrist_position(const IkRig& rig, const std::vector<mat4>& world, int side, float stretch = 1.0f);

// The factor a slot's bone (from its parent slot) is lengthened by in `out`: the arm's stretch for
// the lower arms and hands, 1 for every other slot.
inline float slot_length_factor(Slot s, const IkOutput& out) {
  for (int side = 0; side < 2; ++side)
    if (s == side_slot(Slot::leftLowerArm, side) || s == side_slot(Slot::leftHand, side)) return out.arm_stretch[side];
  return 1.0f;
}

// Per node, the factor its rest translation is multiplied by for the arms' stretch: for each
// side, the children of the nodes on the chain from the upper arm (included) to the hand
// (excluded; without a hand, to the lower arm, included) take that side's factor, every other
// node 1. `factors` is resized to the node count.
void arm_stretch_factors(const Skeleton& skeleton, const IkRig& rig, const std::array<float, 2>& stretch,
                         std::vector<float>& factors);

}  // namespace embody
