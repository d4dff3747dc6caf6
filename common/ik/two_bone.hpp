// Analytic two-bone IK (shoulder-elbow-wrist, hip-knee-ankle) and the frame helpers it needs.
// Pure functions, no allocation.
#pragma once

#include <embody/avatar/math.hpp>

namespace embody {

struct TwoBoneResult {
  vec3 mid{0.0f};      // elbow / knee
  vec3 end{0.0f};      // where the chain's end lands (the target unless out of reach)
  vec3 hinge{0.0f};    // unit bend axis: cross(upper, lower) direction
  bool reached = false;
};

// Distance the chain actually extends to for a target at `distance`, with total length `length`:
// the identity up to (1 - soft) * length, then an exponential approach to `length` (no snap).
float soft_reach(float distance, float length, float soft);

// Places the middle joint for bones `a` (root-mid) and `b` (mid-end) so that the end reaches
// `target` (softened by `soft`, see soft_reach); the bend goes toward `pole` (only its part
// perpendicular to root->target counts; `fallback_pole` when that part vanishes).
TwoBoneResult solve_two_bone(const vec3& root, const vec3& target, float a, float b, const vec3& pole,
                             const vec3& fallback_pole, float soft);

// The rotation taking unit `dir0` to unit `dir1` and `hinge0` (perpendicular to dir0) to the
// part of `hinge1` perpendicular to dir1.
quat align_frames(const vec3& dir0, const vec3& hinge0, const vec3& dir1, const vec3& hinge1);

// `upper` turned about the unit `hinge` until it carries unit `dir0` onto unit `dir1` (both
// perpendicular to the hinge once carried): the lower bone of a two-bone chain from the upper
// one's rotation, when both rest bones lie in the hinge's plane. Cheaper than align_frames.
quat turn_about_hinge(const quat& upper, const vec3& dir0, const vec3& dir1, const vec3& hinge);

// Twist part of q about unit `axis` (swing-twist decomposition), shortest arc.
quat twist_about(const quat& q, const vec3& axis);

// Any unit vector perpendicular to unit v.
vec3 any_perpendicular(const vec3& v);

}  // namespace embody
