// The baseline (Solver::baseline, common/eval/baseline_solver.hpp): what the solver the project started from does.
// Two-bone arms that assume equal bone lengths and bend toward gravity (no pole), the head looking
// where the headset looks, a rigid upright torso under the head, legs that bend when the head
// drops; nothing else.
#include <algorithm>
#include <cmath>

#include <embody/eval/baseline_solver.hpp>
#include <embody/ik/work_pose.hpp>
#include <embody/ik/two_bone.hpp>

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
  w.d[upper] = rotation_between(w.yaw * glm::normalize(rig.slots.bone[upper]), ua);
  w.d[lower] = rotation_between(w.yaw * glm::normalize(rig.slots.bone[lower]), fa);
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
  const vec3 head_t = st.head.position - w.d[head] * (w.yaw * (rig.body.eye_offset * s));
  // Torso: rigid and upright under the head.
  w.p[hips] = head_t - w.yaw * ((rig.slots.rest_pos[head] - rig.slots.rest_pos[hips]) * s);
  for (size_t sl = 1; sl < kBodySlotCount; ++sl) {
    if (rig.slots.node[sl] < 0) continue;
    if (sl != head) inherit(rig, w, sl);
    place(rig, w, sl);
  }
  // Arms.
  for (int side = 0; side < 2; ++side) {
    const size_t ua = side_index(Slot::leftUpperArm, side), la = side_index(Slot::leftLowerArm, side),
                 ha = side_index(Slot::leftHand, side);
    const TrackedPose& tp = side == 0 ? tf.left : tf.right;
    if (!tp.valid) continue;  // the arm stays in its rest pose
    equal_two_bone(rig, w, ua, la, rig.sides[side].upper_arm * s, rig.sides[side].forearm * s, tp.position, vec3(0, -1, 0));
    w.d[ha] = w.d[la];
    place(rig, w, ha);
  }
  // Legs: feet on the floor under the hips; knees bend forward when the head drops.
  for (int side = 0; side < 2; ++side) {
    const size_t ul = side_index(Slot::leftUpperLeg, side), ll = side_index(Slot::leftLowerLeg, side),
                 ft = side_index(Slot::leftFoot, side), to = side_index(Slot::leftToes, side);
    vec3 foot = w.p[hips] + w.yaw * (rig.sides[side].stance * s);
    foot.y = rig.sides[side].ankle_height * s;
    equal_two_bone(rig, w, ul, ll, rig.sides[side].thigh * s, rig.sides[side].shin * s, foot, w.yaw * vec3(0, 0, -1));
    w.d[ft] = quat(1, 0, 0, 0);
    place(rig, w, ft);
    if (rig.slots.node[to] >= 0) {
      w.d[to] = quat(1, 0, 0, 0);
      place(rig, w, to);
    }
  }
  write_output(rig, w, out);
}

}  // namespace embody::ik

namespace embody {

void solve(const IkRig& rig, Solver solver, const Calibration& calibration, const TrackingFrame& tracking,
           IkState& state, float dt, IkOutput& out) {
  ik::solve_guarded(rig, solver == Solver::baseline ? ik::solve_baseline : ik::solve_full, calibration, tracking,
                    state, dt, out);
}

}  // namespace embody
