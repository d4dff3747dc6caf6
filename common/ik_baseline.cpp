// The baseline: what the seed's engine does. Two-bone arms that assume equal bone lengths and
// bend toward gravity (no pole), the head looking where the headset looks, a rigid upright torso
// under the head, legs that bend when the head drops; nothing else.
#include <algorithm>
#include <cmath>

#include "ik_pose.hpp"
#include "two_bone_ik.hpp"

namespace embody::ik {

namespace {

// Equal-length two-bone: the elbow from half the chain length per bone, toward `bend`.
void equal_two_bone(const IkRig& rig, WorkPose& w, size_t upper, size_t lower, float a, float b, const vec3& target,
                    const vec3& bend) {
  const float l = 0.5f * (a + b);
  const vec3 root = w.p[upper];
  vec3 to = target - root;
  float d = glm::length(to);
  vec3 dir = d > 1e-7f ? to / d : vec3(0, -1, 0);
  d = std::min(d, 2.0f * l);
  vec3 perp = bend - dir * glm::dot(bend, dir);
  if (glm::dot(perp, perp) < 1e-10f) perp = any_perpendicular(dir);
  perp = glm::normalize(perp);
  float h = std::sqrt(std::max(0.0f, l * l - 0.25f * d * d));
  vec3 elbow = root + dir * (0.5f * d) + perp * h;
  vec3 hand = root + dir * d;
  vec3 ua = glm::normalize(elbow - root), fa = hand - elbow;
  fa = glm::length(fa) > 1e-7f ? glm::normalize(fa) : ua;
  w.d[upper] = rotation_between(w.yaw * glm::normalize(rig.bone_[upper]), ua);
  w.d[lower] = rotation_between(w.yaw * glm::normalize(rig.bone_[lower]), fa);
  w.p[lower] = root + ua * a;
}

}  // namespace

void solve_baseline(const IkRig& rig, const TrackingFrame& tf, IkState& st, float dt, IkOutput& out) {
  WorkPose w;
  const float s = st.scale;
  w.scale = s;
  const float yaw = view_yaw(st.head.rotation);
  st.body_yaw = yaw;
  w.yaw = yaw_quat(yaw);
  const size_t hips = index(Slot::hips), head = index(Slot::head);
  // Head: look-at (swing only), the head joint under the headset.
  const vec3 look = st.head.rotation * vec3(0, 0, -1);
  w.d[head] = rotation_between(w.yaw * vec3(0, 0, -1), look);
  const vec3 head_t = st.head.position - w.d[head] * (w.yaw * (rig.eye_offset_ * s));
  // Torso: rigid and upright under the head.
  w.p[hips] = head_t - w.yaw * ((rig.rest_pos_[head] - rig.rest_pos_[hips]) * s);
  for (size_t sl = 1; sl < kBodySlotCount; ++sl) {
    if (rig.node_[sl] < 0) continue;
    if (sl != head) inherit(rig, w, sl);
    place(rig, w, sl);
  }
  // Arms.
  for (int side = 0; side < 2; ++side) {
    const int o = side == 0 ? 0 : 4;
    const size_t ua = index(Slot::leftUpperArm) + o, la = index(Slot::leftLowerArm) + o, ha = index(Slot::leftHand) + o;
    const TrackedPose& tp = side == 0 ? tf.left : tf.right;
    if (!tp.valid) continue;  // the arm stays in its rest pose
    equal_two_bone(rig, w, ua, la, rig.arm_a_[side] * s, rig.arm_b_[side] * s, tp.position, vec3(0, -1, 0));
    w.d[ha] = w.d[la];
    place(rig, w, ha);
  }
  // Legs: feet on the floor under the hips; knees bend forward when the head drops.
  for (int side = 0; side < 2; ++side) {
    const int o = side == 0 ? 0 : 4;
    const size_t ul = index(Slot::leftUpperLeg) + o, ll = index(Slot::leftLowerLeg) + o, ft = index(Slot::leftFoot) + o,
                 to = index(Slot::leftToes) + o;
    vec3 foot = w.p[hips] + w.yaw * (rig.stance_[side] * s);
    foot.y = rig.ankle_height_[side] * s;
    equal_two_bone(rig, w, ul, ll, rig.leg_a_[side] * s, rig.leg_b_[side] * s, foot, w.yaw * vec3(0, 0, -1));
    w.d[ft] = quat(1, 0, 0, 0);
    place(rig, w, ft);
    if (rig.node_[to] >= 0) {
      w.d[to] = quat(1, 0, 0, 0);
      place(rig, w, to);
    }
  }
  write_output(rig, w, out);
}

}  // namespace embody::ik
