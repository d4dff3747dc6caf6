// Whether a posed avatar keeps to its joints' limits: elbows and knees bent the wrong way. For
// ik-eval and the tests; poses come from apply_ik_output (room space).
#pragma once

#include <vector>

#include <embody/avatar/math.hpp>
#include <embody/avatar/skeleton.hpp>
#include <embody/ik/rig.hpp>

namespace embody {

// A hinge bent the wrong way by more than this many degrees is a violation (the issue's "more
// than 10 degrees past a limit"): less is within what a real elbow or knee gives.
inline constexpr float kJointLimitToleranceDeg = 10.0f;

// The signed bend, degrees, of the elbow (knee) of `side`: the angle from the upper bone's line to
// the lower bone, about the rest hinge (IkRig elbow_hinge / knee_hinge) carried by the upper bone's
// posed rotation. Positive is the natural flexion, negative the wrong way, 0 straight. The lower
// bone ends where its own node carries the rest wrist (ankle), so a hand or foot bone parented
// elsewhere (a rig's IK control bone) does not count. `stretch`: that arm's IkOutput::arm_stretch.
float elbow_bend_deg(const Skeleton& skeleton, const IkRig& rig, const std::vector<mat4>& world, int side,
                     float stretch = 1.0f);
float knee_bend_deg(const Skeleton& skeleton, const IkRig& rig, const std::vector<mat4>& world, int side);

}  // namespace embody
