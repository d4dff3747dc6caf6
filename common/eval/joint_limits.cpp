#include <embody/eval/joint_limits.hpp>

#include <cmath>

namespace embody {

namespace {

// Where the rest position of node `end` sits in node `lower`'s own rest frame.
vec3 rest_point_in(const Skeleton& skeleton, int lower, int end) {
  return vec3(glm::inverse(skeleton.nodes[lower].rest_world) * glm::vec4(skeleton.nodes[end].world_position(), 1.0f));
}

float hinge_bend_deg(const IkRig& rig, const std::vector<mat4>& world, Slot upper, Slot lower, const vec3& end_in_lower,
                     const vec3& rest_hinge) {
  const mat4& upper_world = world[rig.node(upper)];
  const mat4& lower_world = world[rig.node(lower)];
  const vec3 root = vec3(upper_world[3]), mid = vec3(lower_world[3]);
  const vec3 end = vec3(lower_world * glm::vec4(end_in_lower, 1.0f));
  // The hinge in the upper bone's own frame, carried by its posed rotation into the room. Rest
  // rotations are in the rig's body frame and the placement maps that frame into the room, so at
  // rest this is the hinge turned by the placement's yaw.
  const quat posed = decompose(upper_world).rotation;
  const vec3 hinge = posed * (glm::conjugate(rig.rest_rotation(upper)) * rest_hinge);
  const vec3 a = mid - root, b = end - mid;
  if (glm::length(a) < 1e-6f || glm::length(b) < 1e-6f) return 0.0f;
  const vec3 an = glm::normalize(a), bn = glm::normalize(b);
  return std::atan2(glm::dot(glm::cross(an, bn), hinge), glm::dot(an, bn)) * 57.29578f;
}

}  // namespace

float elbow_bend_deg(const Skeleton& skeleton, const IkRig& rig, const std::vector<mat4>& world, int side,
                     float stretch) {
  const Slot lower = side_slot(Slot::leftLowerArm, side), hand = side_slot(Slot::leftHand, side);
  // The stretch lengthens every translation below the forearm's node down to the hand.
  const vec3 wrist = rig.has(hand) ? rest_point_in(skeleton, rig.node(lower), rig.node(hand)) * stretch
                                   : rig.sides[side].wrist_in_forearm * stretch;
  return hinge_bend_deg(rig, world, side_slot(Slot::leftUpperArm, side), lower, wrist, rig.sides[side].elbow_hinge);
}

float knee_bend_deg(const Skeleton& skeleton, const IkRig& rig, const std::vector<mat4>& world, int side) {
  const Slot lower = side_slot(Slot::leftLowerLeg, side);
  const vec3 ankle = rest_point_in(skeleton, rig.node(lower), rig.node(side_slot(Slot::leftFoot, side)));
  return hinge_bend_deg(rig, world, side_slot(Slot::leftUpperLeg, side), lower, ankle, rig.sides[side].knee_hinge);
}

}  // namespace embody
