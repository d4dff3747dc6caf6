// Geometry of a body in its rest pose: the up axis, the facing, anatomical sides and the pose.
// Works on slot maps whose left/right may still be wrong; it is what decides them.
#pragma once

#include <string>
#include <vector>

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
  bool facing_found = false;   // some cue showed the facing (false: a guess)
  std::string facing_from;     // the strongest cue that agrees, or "default"
  std::vector<FacingVote> votes;  // every cue that showed, agreeing or not
  float confidence = 0.0f;     // 0..1: how much the cues agree (0 without any)
  std::string disagreement;    // "" or which strong cues disagreed with which
};

// Up = hips -> head (snapped to an axis when close). Forward, side-blind, by agreeing cues that
// each vote with a weight: the toes, the face bones in front of the head, the knees (the highest
// bend of the leg, so a backward hock does not count), the elbows (they bend backward), the thumbs
// (in front of the fingers in a T or A pose), the mesh's volume (weak). The axis comes from the
// first of toes, face, knees, thumbs, elbows that shows; the weighted vote says which way along
// it. No cue: +Z of the file. Needs hips, head and both upper legs in `m`; reads the thumb slots
// when `m` has them.
BodyFrame body_frame(const RigGraph& g, const HumanoidMap& m);

// 0..1: how clearly the group's left limb lies on the frame's left of its right one (arms or legs).
float side_clarity(const RigGraph& g, const BodyFrame& f, const HumanoidMap& m, bool arms);

// Swaps left and right slots of one limb group so that the left group is on the frame's left.
// Returns whether it swapped. Groups: arms (shoulder, arm, hand, fingers) or legs.
bool put_on_anatomical_side(const RigGraph& g, const BodyFrame& f, HumanoidMap& m, bool arms);

// "T", "A" or "other" from the rest-pose arm and leg angles.
std::string rest_pose(const RigGraph& g, const BodyFrame& f, const HumanoidMap& m);

}  // namespace embody
