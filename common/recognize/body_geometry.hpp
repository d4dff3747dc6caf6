// Geometry of a body in its rest pose: the up axis, the facing, anatomical sides and the pose.
// Works on slot maps whose left/right may still be wrong; it is what decides them.
#pragma once

#include <string>

#include <embody/avatar/humanoid.hpp>
#include <embody/recognize/rig_graph.hpp>

namespace embody {

// The nearest of +-X, +-Y, +-Z when `v` lies within `max_degrees` of it, else `v` normalised.
// A zero vector gives +Y.
vec3 snap_to_axis(const vec3& v, float max_degrees);

// The part of `v` perpendicular to unit `up`.
vec3 flatten(const vec3& v, const vec3& up);

struct BodyFrame {
  vec3 up{0, 1, 0};
  vec3 forward{0, 0, 1};
  vec3 left{1, 0, 0};          // cross(up, forward): the avatar's own left
  bool facing_found = false;   // from toes, face or knees (false: a guess)
  std::string facing_from;     // "toes", "face", "knees" or "default"
};

// Up = hips -> head (snapped to an axis when close). Forward, side-blind: the feet's toe
// direction, else the face bones in front of the head, else the knees' bend; else +Z of the file.
// Needs hips, head and both upper legs in `m`.
BodyFrame body_frame(const RigGraph& g, const HumanoidMap& m);

// Swaps left and right slots of one limb group so that the left group is on the frame's left.
// Returns whether it swapped. Groups: arms (shoulder, arm, hand, fingers) or legs.
bool put_on_anatomical_side(const RigGraph& g, const BodyFrame& f, HumanoidMap& m, bool arms);

// "T", "A" or "other" from the rest-pose arm and leg angles.
std::string rest_pose(const RigGraph& g, const BodyFrame& f, const HumanoidMap& m);

}  // namespace embody
