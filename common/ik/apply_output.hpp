// Poses a Skeleton with an IkOutput the way a client does (protocol/PROTOCOL.md 4.2, "Placing the
// avatar"): the placement above the scene roots, rest TRS everywhere except the slots' rotations
// and the hips translation. For evaluation and tests, not for the tick path (it writes into a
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
// ends at its forearm, the forearm's tail the IK drove.
vec3 wrist_position(const IkRig& rig, const std::vector<mat4>& world, int side);

}  // namespace embody
