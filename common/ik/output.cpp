// Work pose -> snapshot entry, tracker mappings and the lost-controller fallback.
#include <algorithm>
#include <cmath>

#include <embody/ik/work_pose.hpp>

namespace embody {
namespace ik {

namespace {

// F * q * F for the reflection F = diag(-1, 1, 1): the rotation seen through a mirrored parent.
inline quat reflect_x(const quat& q) { return quat(q.w, q.x, -q.y, -q.z); }

}  // namespace

void write_output(const IkRig& rig, const WorkPose& w, IkOutput& out) {
  out.scale = w.scale;
  out.arm_stretch = w.arm_stretch;
  out.root_rotation = quat_normalize(yaw_qmul(w.yaw, rig.body.align));
  const size_t hips = index(Slot::hips);
  // Root on the floor, horizontally under where the rest hips would be.
  vec3 rest_hips = yaw_rotate(w.yaw, rig.slots.rest_pos[hips] * w.scale);
  out.root_position = vec3(w.p[hips].x - rest_hips.x, -rig.body.floor_y * w.scale, w.p[hips].z - rest_hips.z);
  vec3 model = conj(out.root_rotation) * ((w.p[hips] - out.root_position) / w.scale);
  out.hips_translation = vec3(rig.body.hips_parent_inverse * glm::vec4(model, 1.0f));
  // Posed world rotation of slot s: G_s * A_s with G_s = D_s * yaw and A_s its rest rotation;
  // its glTF parent's: G_p * P_s (the parent slot's G; intermediate nodes are rigid). Without a
  // mirror the local rotation is conj(G_p * P_s) * (G_s * A_s), since A_s = P_s * rest_local.
  // When the glTF parent is the parent slot's own node, P_s = A_p: its posed rotation is reused;
  // otherwise the parent slot's G is (computed once per slot, not once per child).
  std::array<quat, kBodySlotCount> g, h;
  for (size_t s = 0; s < kBodySlotCount; ++s)
    if (rig.slots.node[s] >= 0) {
      g[s] = qmul_yaw(w.d[s], w.yaw);
      h[s] = qmul(g[s], rig.slots.rest_rot[s]);
    }
  for (size_t s = 0; s < kBodySlotCount; ++s) {
    if (rig.slots.node[s] < 0) {
      out.local_rotation[s] = quat(1, 0, 0, 0);
      continue;
    }
    const int ps = rig.slots.parent[s];
    quat l;
    if (!rig.slots.parent_reflect[s]) {
      const quat parent = ps >= 0 && rig.slots.parent_is_slot[s] ? h[ps]
                                                           : qmul(ps >= 0 ? g[ps] : w.yaw, rig.slots.parent_rot[s]);
      l = qmul_conj(parent, h[s]);
    } else {
      // Seen through a mirrored parent the relative turn is reflected (F q F, F = diag(-1, 1, 1)).
      quat q = ps >= 0 ? conj(w.d[ps]) * w.d[s] : w.d[s];
      quat rp = w.yaw * rig.slots.parent_rot[s];
      l = reflect_x(conj(rp) * q * rp) * rig.slots.rest_local_rot[s];
    }
    out.local_rotation[s] = unit_w_positive(l);
  }
}

void write_rest(const IkRig& rig, float scale, const vec3& position, float yaw, IkOutput& out) {
  WorkPose w;
  w.yaw = yaw_quat(yaw);
  w.scale = scale;
  const size_t hips = index(Slot::hips);
  w.p[hips] = vec3(position.x, (rig.slots.rest_pos[hips].y - rig.body.floor_y) * scale, position.z);
  write_output(rig, w, out);
}

HandTarget hand_target(const IkRig& rig, int side, const TrackedPose& pose, const vec3& head_joint,
                       const quat& head_yaw, const quat& body_yaw, float scale, float dt, IkState::Hand& hs) {
  constexpr float kHold = 0.5f, kRelax = 1.0f;  // seconds
  HandTarget t;
  if (pose.valid) {
    hs.ever_valid = true;
    hs.lost_for = 0.0f;
    hs.held_position = yaw_rotate(conj(head_yaw), pose.position - head_joint);
    hs.held_rotation = yaw_qmul(conj(head_yaw), pose.rotation);
    t.position = pose.position;
    t.rotation = pose.rotation;
    t.tracked = true;
    return t;
  }
  hs.lost_for = std::min(hs.lost_for + dt, 1e6f);
  // Relaxed: the arm hanging at the side, hand a little in front of the thigh.
  const size_t ua = side_index(Slot::leftUpperArm, side), la = side_index(Slot::leftLowerArm, side);
  const float len = (rig.sides[side].upper_arm + rig.sides[side].forearm);
  vec3 relaxed_pos = (rig.slots.rest_pos[ua] - rig.slots.rest_pos[index(Slot::head)] + vec3(0.0f, -0.96f * len, -0.06f * len)) * scale;
  vec3 arm_dir = rig.slots.bone[ua] + rig.slots.bone[la];
  arm_dir = glm::length(arm_dir) > 1e-8f ? glm::normalize(arm_dir) : vec3(0, -1, 0);
  quat relaxed_rot = glm::normalize(rotation_between(arm_dir, vec3(0, -1, 0)) * rig.sides[side].hand_frame);
  float w = hs.ever_valid ? smoothstep01((hs.lost_for - kHold) / kRelax) : 1.0f;
  // Held: where it was relative to the head (it follows the user walking and turning);
  // relaxed: hanging at the body's side.
  t.position = head_joint + glm::mix(yaw_rotate(head_yaw, hs.held_position), yaw_rotate(body_yaw, relaxed_pos), w);
  t.rotation = glm::normalize(glm::slerp(yaw_qmul(head_yaw, hs.held_rotation), yaw_qmul(body_yaw, relaxed_rot), w));
  return t;
}

}  // namespace ik

TrackedPose headset_from_head(const IkRig& rig, const vec3& head_position, const quat& node_rotation, float scale) {
  TrackedPose p;
  p.valid = true;
  p.rotation = glm::normalize(node_rotation * ik::conj(rig.slots.rest_rot[index(Slot::head)]));
  p.position = head_position + p.rotation * (rig.body.eye_offset * scale);
  return p;
}

TrackedPose controller_from_hand(const IkRig& rig, int side, const vec3& hand_position, const quat& node_rotation) {
  TrackedPose p;
  p.valid = true;
  const size_t hand = side_index(Slot::leftHand, side);
  p.rotation = glm::normalize(node_rotation * ik::conj(rig.slots.rest_rot[hand]) * rig.sides[side].hand_frame);
  p.position = hand_position;
  return p;
}

}  // namespace embody
