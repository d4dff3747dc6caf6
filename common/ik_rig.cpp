#include "ik_rig.hpp"

#include <algorithm>
#include <cmath>

namespace embody {

namespace {

vec3 safe_normalize(const vec3& v, const vec3& fallback) {
  float l = glm::length(v);
  return l > 1e-8f ? v / l : fallback;
}

// Rotation whose columns are the body axes expressed in the model: maps model -> body frame.
quat align_from(vec3 up, vec3 forward) {
  up = safe_normalize(up, vec3(0, 1, 0));
  forward = forward - up * glm::dot(forward, up);
  if (glm::length(forward) < 1e-4f) {
    forward = std::abs(up.y) < 0.9f ? vec3(0, 1, 0) - up * up.y : vec3(0, 0, 1) - up * up.z;
  }
  forward = glm::normalize(forward);
  vec3 right = glm::cross(forward, up);
  // Body axes in model space are right, up, -forward (columns); the inverse maps model -> body.
  glm::mat3 body_in_model(right, up, -forward);
  return glm::normalize(glm::quat_cast(glm::transpose(body_in_model)));
}

}  // namespace

IkRig::IkRig(const Skeleton& skeleton, const HumanoidMap& map) {
  node_.fill(-1);
  parent_slot_.fill(-1);
  for (auto& q : rest_rot_) q = quat(1, 0, 0, 0);
  for (auto& q : parent_rot_) q = quat(1, 0, 0, 0);
  for (auto& q : rest_local_rot_) q = quat(1, 0, 0, 0);
  parent_reflect_.fill(0);
  hand_frame_.fill(quat(1, 0, 0, 0));

  // 1. The map must be a humanoid with every required slot on a real node.
  if (!map.humanoid) {
    error_ = "not a humanoid: " + map.reason;
    return;
  }
  const int n_nodes = static_cast<int>(skeleton.nodes.size());
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    int n = map.nodes[i];
    if (n >= n_nodes) {
      error_ = std::string("slot ") + std::string(slot_name(slot_at(i))) + " names node " + std::to_string(n) +
               " of " + std::to_string(n_nodes);
      return;
    }
    node_[i] = n;
  }
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    if (is_required(slot_at(i)) && node_[i] < 0) {
      error_ = std::string("required slot ") + std::string(slot_name(slot_at(i))) + " is missing";
      return;
    }
  }

  // 2. Body frame from the map's facing and up (geometry when they are degenerate).
  auto world_pos = [&](int n) { return skeleton.nodes[n].world_position(); };
  vec3 up = map.up, forward = map.forward;
  if (glm::length(up) < 1e-6f) up = world_pos(node(Slot::head)) - world_pos(node(Slot::hips));
  if (glm::length(forward) < 1e-6f) {
    vec3 left = world_pos(node(Slot::leftUpperLeg)) - world_pos(node(Slot::rightUpperLeg));
    forward = glm::cross(left, up);
  }
  align_ = align_from(up, forward);

  // 3. Per slot: rest world position / rotation in the body frame, the glTF parent's rotation.
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    int n = node_[i];
    if (n < 0) continue;
    const SkeletonNode& sn = skeleton.nodes[n];
    Transform w = decompose(sn.rest_world);
    rest_pos_[i] = align_ * w.translation;
    rest_rot_[i] = glm::normalize(align_ * w.rotation);
    rest_local_rot_[i] = glm::normalize(sn.rest.rotation);
    if (sn.parent >= 0) {
      Transform pw = decompose(skeleton.nodes[sn.parent].rest_world);
      parent_rot_[i] = glm::normalize(align_ * pw.rotation);
      parent_reflect_[i] = pw.scale.x < 0.0f ? 1 : 0;
    } else {
      parent_rot_[i] = align_;
    }
    for (int p = sn.parent; p >= 0; p = skeleton.nodes[p].parent) {
      auto it = std::find(node_.begin(), node_.end(), p);
      if (it != node_.end()) {
        parent_slot_[i] = static_cast<int>(it - node_.begin());
        parent_is_slot_[i] = p == sn.parent ? 1 : 0;
        break;
      }
    }
  }
  {
    int hp = skeleton.nodes[node(Slot::hips)].parent;
    hips_parent_inverse_ = hp >= 0 ? glm::inverse(skeleton.nodes[hp].rest_world) : mat4(1.0f);
  }

  // 4. Chains: each slot's bone runs to the next present slot down its chain.
  auto first_present = [&](std::initializer_list<Slot> slots) {
    for (Slot s : slots)
      if (has(s)) return static_cast<int>(index(s));
    return -1;
  };
  auto set_bone = [&](Slot s, int child) {
    if (has(s) && child >= 0) bone_[index(s)] = rest_pos_[child] - rest_pos_[index(s)];
  };
  set_bone(Slot::hips, first_present({Slot::spine}));
  set_bone(Slot::spine, first_present({Slot::chest, Slot::neck, Slot::head}));
  set_bone(Slot::chest, first_present({Slot::neck, Slot::head}));
  set_bone(Slot::neck, first_present({Slot::head}));
  for (int side = 0; side < 2; ++side) {
    const int o = side == 0 ? 0 : 4;
    const Slot sh = slot_at(index(Slot::leftShoulder) + o), ua = slot_at(index(Slot::leftUpperArm) + o),
               la = slot_at(index(Slot::leftLowerArm) + o), ha = slot_at(index(Slot::leftHand) + o);
    const Slot ul = side == 0 ? Slot::leftUpperLeg : Slot::rightUpperLeg;
    const Slot ll = side == 0 ? Slot::leftLowerLeg : Slot::rightLowerLeg;
    const Slot ft = side == 0 ? Slot::leftFoot : Slot::rightFoot;
    const Slot to = side == 0 ? Slot::leftToes : Slot::rightToes;
    set_bone(sh, static_cast<int>(index(ua)));
    set_bone(ua, static_cast<int>(index(la)));
    set_bone(la, static_cast<int>(index(ha)));
    set_bone(ul, static_cast<int>(index(ll)));
    set_bone(ll, static_cast<int>(index(ft)));
    if (has(to)) set_bone(ft, static_cast<int>(index(to)));
    arm_a_[side] = glm::length(bone_[index(ua)]);
    arm_b_[side] = glm::length(bone_[index(la)]);
    leg_a_[side] = glm::length(bone_[index(ul)]);
    leg_b_[side] = glm::length(bone_[index(ll)]);
  }
  const int top = first_present({Slot::neck, Slot::head});
  torso_length_ = glm::length(rest_pos_[top] - rest_pos_[index(Slot::hips)]);
  const float body_len = glm::length(rest_pos_[index(Slot::head)] - rest_pos_[index(Slot::hips)]);
  if (!(body_len > 1e-6f) || !(arm_a_[0] > 0 && arm_b_[0] > 0 && arm_a_[1] > 0 && arm_b_[1] > 0 &&
                               leg_a_[0] > 0 && leg_b_[0] > 0 && leg_a_[1] > 0 && leg_b_[1] > 0)) {
    error_ = "degenerate rest pose: a required bone has zero length";
    return;
  }

  // 5. Floor and eyes. The floor is the lowest point of the mesh bounds (or of the joints), but
  //    never far below the feet; the eyes sit forward and up of the head joint.
  float lowest_foot = std::min(rest_pos_[index(Slot::leftFoot)].y, rest_pos_[index(Slot::rightFoot)].y);
  for (Slot s : {Slot::leftToes, Slot::rightToes})
    if (has(s)) lowest_foot = std::min(lowest_foot, rest_pos_[index(s)].y);
  float floor = lowest_foot, top_y = rest_pos_[index(Slot::head)].y;
  bool any_bounds = false;
  if (skeleton.bounds.valid) {
    float lo = 1e30f, hi = -1e30f;
    for (int c = 0; c < 8; ++c) {
      vec3 p((c & 1) ? skeleton.bounds.max.x : skeleton.bounds.min.x, (c & 2) ? skeleton.bounds.max.y : skeleton.bounds.min.y,
             (c & 4) ? skeleton.bounds.max.z : skeleton.bounds.min.z);
      float y = (align_ * p).y;
      lo = std::min(lo, y);
      hi = std::max(hi, y);
    }
    any_bounds = true;
    floor = std::min(lowest_foot, lo);
    top_y = hi;
  } else {
    for (const auto& sn : skeleton.nodes) {
      float y = (align_ * sn.world_position()).y;
      floor = std::min(floor, y);
      top_y = std::max(top_y, y);
    }
  }
  const float leg_len = 0.5f * (leg_a_[0] + leg_b_[0] + leg_a_[1] + leg_b_[1]);
  floor = std::max(floor, lowest_foot - 0.25f * leg_len);
  floor_y_ = floor;
  const float head_y = rest_pos_[index(Slot::head)].y;
  float head_len = std::clamp(top_y - head_y, 0.12f * body_len, 0.45f * body_len);
  if (!any_bounds && top_y - head_y < 0.12f * body_len) head_len = 0.3f * body_len;
  eye_offset_ = vec3(0.0f, 0.45f * head_len, -0.45f * head_len);
  eye_height_ = head_y + eye_offset_.y - floor_y_;
  set_bone(Slot::head, -1);
  bone_[index(Slot::head)] = eye_offset_;

  // 6. Hands: fingers direction and thumb side from rest geometry, elbow and knee hinge axes.
  for (int side = 0; side < 2; ++side) {
    const int o = side == 0 ? 0 : 4;
    const Slot ua = slot_at(index(Slot::leftUpperArm) + o), la = slot_at(index(Slot::leftLowerArm) + o),
               ha = slot_at(index(Slot::leftHand) + o);
    const int hand_node = node(ha);
    const vec3 hand = rest_pos_[index(ha)];
    const float tiny = 1e-3f * body_len;
    const vec3 forearm = glm::normalize(bone_[index(la)]);
    auto body_pos = [&](int n) { return align_ * world_pos(n); };
    // Fingers: the mean of the finger slots (thumb excluded), else of every descendant.
    vec3 sum(0.0f);
    int count = 0;
    for (int f = 1; f < 5; ++f) {
      int fn = map.nodes[index(side == 0 ? Slot::leftThumb : Slot::rightThumb) + f];
      if (fn < 0 || fn >= n_nodes) continue;
      vec3 d = body_pos(fn) - hand;
      if (glm::length(d) < tiny)  // a knuckle on the wrist: use its chain's far end
        for (int c : skeleton.descendants(fn)) d = body_pos(c) - hand;
      if (glm::length(d) >= tiny) {
        sum += glm::normalize(d);
        ++count;
      }
    }
    if (count == 0)
      for (int c : skeleton.descendants(hand_node)) {
        vec3 d = body_pos(c) - hand;
        if (glm::length(d) >= tiny) {
          sum += glm::normalize(d);
          ++count;
        }
      }
    vec3 fingers = count > 0 ? safe_normalize(sum, forearm) : forearm;
    if (glm::dot(fingers, forearm) < 0.0f) fingers = forearm;  // a helper pointing back: not fingers
    // Thumb side: the thumb's chain, else the body's forward.
    vec3 thumb(0.0f);
    int tn = map.nodes[index(side == 0 ? Slot::leftThumb : Slot::rightThumb)];
    if (tn >= 0 && tn < n_nodes) {
      vec3 d = body_pos(tn) - hand;
      for (int c : skeleton.descendants(tn)) d += body_pos(c) - hand;
      thumb = d - fingers * glm::dot(d, fingers);
    }
    if (glm::length(thumb) < tiny) thumb = vec3(0, 0, -1) - fingers * glm::dot(vec3(0, 0, -1), fingers);
    if (glm::length(thumb) < 1e-4f) thumb = vec3(0, 1, 0) - fingers * fingers.y;
    thumb = glm::normalize(thumb);
    const vec3 z = -fingers, y = thumb, x = glm::cross(y, z);
    hand_frame_[side] = glm::normalize(glm::quat_cast(glm::mat3(x, y, z)));

    // Elbow: flexion moves the forearm toward the front in a straight rest arm; a bent rest arm
    // shows its own bend.
    const vec3 upper = glm::normalize(bone_[index(ua)]);
    vec3 flex = forearm - upper * glm::dot(forearm, upper);
    if (glm::length(flex) < 0.05f) flex = vec3(0, 0, -1) - upper * glm::dot(vec3(0, 0, -1), upper);
    if (glm::length(flex) < 1e-4f) flex = vec3(0, 1, 0) - upper * upper.y;
    elbow_hinge_[side] = glm::normalize(glm::cross(upper, glm::normalize(flex)));
    // Knee: the shin flexes backward.
    const Slot ul = side == 0 ? Slot::leftUpperLeg : Slot::rightUpperLeg;
    const Slot ll = side == 0 ? Slot::leftLowerLeg : Slot::rightLowerLeg;
    const Slot ft = side == 0 ? Slot::leftFoot : Slot::rightFoot;
    const vec3 thigh = glm::normalize(bone_[index(ul)]), shin = glm::normalize(bone_[index(ll)]);
    vec3 kflex = shin - thigh * glm::dot(shin, thigh);
    if (glm::length(kflex) < 0.05f || glm::dot(kflex, vec3(0, 0, 1)) < 0.0f)
      kflex = vec3(0, 0, 1) - thigh * glm::dot(vec3(0, 0, 1), thigh);
    if (glm::length(kflex) < 1e-4f) kflex = vec3(0, 1, 0) - thigh * thigh.y;
    knee_hinge_[side] = glm::normalize(glm::cross(thigh, glm::normalize(kflex)));
    ankle_height_[side] = rest_pos_[index(ft)].y - floor_y_;
    // Standing feet: under the hip joints (a spread-legged rest pose is no stance), at the rest
    // foot's forward offset.
    const vec3 hip_joint = rest_pos_[index(ul)] - rest_pos_[index(Slot::hips)];
    const vec3 rest_foot = rest_pos_[index(ft)] - rest_pos_[index(Slot::hips)];
    stance_[side] = vec3(1.1f * hip_joint.x, 0.0f, rest_foot.z);
    // Standing hips height: the legs straight (up to the solver's soft reach) above the ankles.
    float stand = ankle_height_[side] + 0.98f * (leg_a_[side] + leg_b_[side]) - hip_joint.y;
    hips_stand_ = side == 0 ? stand : std::min(hips_stand_, stand);
  }
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    const float l = glm::length(bone_[i]);
    bone_dir_[i] = l > 1e-12f ? bone_[i] / l : vec3(0.0f);
  }
  for (int side = 0; side < 2; ++side) {
    const int o = side == 0 ? 0 : 4;
    const vec3 ua = bone_dir_[index(Slot::leftUpperArm) + o], la = bone_dir_[index(Slot::leftLowerArm) + o];
    const vec3 ul = bone_dir_[index(Slot::leftUpperLeg) + o], ll = bone_dir_[index(Slot::leftLowerLeg) + o];
    arm_planar_[side] = std::abs(glm::dot(ua, elbow_hinge_[side])) < 1e-5f && std::abs(glm::dot(la, elbow_hinge_[side])) < 1e-5f;
    leg_planar_[side] = std::abs(glm::dot(ul, knee_hinge_[side])) < 1e-5f && std::abs(glm::dot(ll, knee_hinge_[side])) < 1e-5f;
  }
  if (!(eye_height_ > 0.0f)) {
    error_ = "degenerate rest pose: the eyes are not above the floor";
    return;
  }
  valid_ = true;
}

}  // namespace embody
