// build_ik_rig: the rig's rest-pose measures (common/ik/rig.hpp), one small step per function, run in
// order by build_ik_rig at the end of this file. Each step reads what the steps before it wrote.
#include <embody/ik/rig.hpp>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <utility>

namespace embody {

namespace {

vec3 safe_normalize(const vec3& v, const vec3& fallback) {
  float l = glm::length(v);
  return l > 1e-8f ? v / l : fallback;
}

// `v` without its part along the unit vector `axis`.
vec3 across(const vec3& v, const vec3& axis) { return v - axis * glm::dot(v, axis); }

// ---- 1. the slots' nodes ----------------------------------------------------------------------

// Copies the map's body slots; false (and `failure` says why) when the map is no humanoid, names a
// node the skeleton does not have, or lacks a required slot.
bool take_slot_nodes(const Skeleton& skeleton, const HumanoidMap& map, IkRig& rig) {
  if (!map.humanoid) {
    rig.failure = "not a humanoid: " + map.reason;
    return false;
  }
  const int n_nodes = static_cast<int>(skeleton.nodes.size());
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    int n = map.nodes[i];
    if (n >= n_nodes) {
      rig.failure = std::string("slot ") + std::string(slot_name(slot_at(i))) + " names node " + std::to_string(n) +
                    " of " + std::to_string(n_nodes);
      return false;
    }
    rig.slots.node[i] = n;
  }
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    if (is_required(slot_at(i)) && rig.slots.node[i] < 0) {
      rig.failure = std::string("required slot ") + std::string(slot_name(slot_at(i))) + " is missing";
      return false;
    }
  }
  return true;
}

// ---- 2. the body frame ------------------------------------------------------------------------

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

// From the map's facing and up; from the rest geometry when they are degenerate (up: hips ->
// head, forward: left hip joint -> right one turned about up).
quat body_alignment(const Skeleton& skeleton, const HumanoidMap& map, const RigSlots& slots) {
  auto world_pos = [&](Slot s) { return skeleton.nodes[slots.node[index(s)]].world_position(); };
  vec3 up = map.up, forward = map.forward;
  if (glm::length(up) < 1e-6f) up = world_pos(Slot::head) - world_pos(Slot::hips);
  if (glm::length(forward) < 1e-6f) {
    vec3 left = world_pos(Slot::leftUpperLeg) - world_pos(Slot::rightUpperLeg);
    forward = glm::cross(left, up);
  }
  return align_from(up, forward);
}

// ---- 3. the rest pose -------------------------------------------------------------------------

// The nearest ancestor of `node` that is a slot's node (the first slot naming it), and whether it
// is the direct glTF parent; -1 when none is.
void find_parent_slot(const Skeleton& skeleton, int node, RigSlots& slots, size_t i) {
  const int parent = skeleton.nodes[node].parent;
  for (int p = parent; p >= 0; p = skeleton.nodes[p].parent) {
    auto it = std::find(slots.node.begin(), slots.node.end(), p);
    if (it != slots.node.end()) {
      slots.parent[i] = static_cast<int>(it - slots.node.begin());
      slots.parent_is_slot[i] = p == parent ? 1 : 0;
      return;
    }
  }
}

// Per present slot: rest world position and rotation in the body frame, the node's own rest
// rotation, its glTF parent's world rotation (and mirroring), its parent slot.
void measure_rest_pose(const Skeleton& skeleton, const quat& align, RigSlots& slots) {
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    int n = slots.node[i];
    if (n < 0) continue;
    const SkeletonNode& sn = skeleton.nodes[n];
    Transform w = decompose(sn.rest_world);
    slots.rest_pos[i] = align * w.translation;
    slots.rest_rot[i] = glm::normalize(align * w.rotation);
    slots.rest_local_rot[i] = glm::normalize(sn.rest.rotation);
    if (sn.parent >= 0) {
      Transform pw = decompose(skeleton.nodes[sn.parent].rest_world);
      slots.parent_rot[i] = glm::normalize(align * pw.rotation);
      slots.parent_reflect[i] = pw.scale.x < 0.0f ? 1 : 0;
    } else {
      slots.parent_rot[i] = align;
    }
    find_parent_slot(skeleton, n, slots, i);
  }
}

// An arm that ends at its forearm (low-poly rigs, the hand modelled into the forearm's mesh): the
// hand slot's rest point is the forearm's tail, the wrist the IK drives and the controller holds,
// and its rest rotation the forearm's (the mesh's hand rides on the forearm). The tail is the
// forearm's end tip (its farthest node below, "forearm_end"), else, with nothing or only stubs
// (twist helpers) below it, the forearm taken 0.9 of the upper arm long along the upper arm: the
// skeleton then says nothing of its length, 0.9 is the human ratio, and the rest arm is straight
// in the T and A poses the classifier accepts. Fingers that hang straight from the forearm (the
// map's finger slots below it) start where the palm ends: the wrist is their roots' mean, not the
// farthest fingertip.
std::optional<vec3> finger_start(const Skeleton& skeleton, const HumanoidMap& map, const quat& align, int forearm, int side) {
  vec3 sum(0.0f);
  int count = 0;
  for (int f = 0; f < 5; ++f) {
    const int n = map.nodes[side_index(Slot::leftThumb, side) + f];
    if (n >= 0 && skeleton.is_ancestor(forearm, n)) sum += align * skeleton.nodes[n].world_position(), ++count;
  }
  if (count == 0) return std::nullopt;
  return sum / float(count);
}

void place_missing_wrists(const Skeleton& skeleton, const HumanoidMap& map, const quat& align, RigSlots& slots,
                          std::array<RigSide, 2>& sides) {
  for (int side = 0; side < 2; ++side) {
    const size_t ha = side_index(Slot::leftHand, side), la = side_index(Slot::leftLowerArm, side);
    if (slots.node[ha] >= 0) continue;
    const vec3 elbow = slots.rest_pos[la], upper = elbow - slots.rest_pos[side_index(Slot::leftUpperArm, side)];
    vec3 wrist = elbow + 0.9f * upper;
    float far = 0.25f * glm::length(upper);
    for (int c : skeleton.descendants(slots.node[la])) {
      if (skeleton.nodes[c].mesh >= 0) continue;
      const vec3 p = align * skeleton.nodes[c].world_position();
      if (glm::length(p - elbow) > far) far = glm::length(p - elbow), wrist = p;
    }
    if (auto start = finger_start(skeleton, map, align, slots.node[la], side)) wrist = *start;
    slots.rest_pos[ha] = wrist;
    slots.rest_rot[ha] = slots.rest_rot[la];
    slots.parent[ha] = static_cast<int>(la);
    const mat4& forearm = skeleton.nodes[slots.node[la]].rest_world;
    sides[side].wrist_in_forearm = vec3(glm::inverse(forearm) * glm::vec4(glm::inverse(align) * wrist, 1.0f));
  }
}

// The hips' translation is written in its glTF parent's space.
mat4 hips_parent_inverse(const Skeleton& skeleton, const RigSlots& slots) {
  int hp = skeleton.nodes[slots.node[index(Slot::hips)]].parent;
  return hp >= 0 ? glm::inverse(skeleton.nodes[hp].rest_world) : mat4(1.0f);
}

// ---- 4. the chains ----------------------------------------------------------------------------

bool present(const RigSlots& slots, Slot s) { return slots.node[index(s)] >= 0; }

int first_present(const RigSlots& slots, std::initializer_list<Slot> candidates) {
  for (Slot s : candidates)
    if (present(slots, s)) return static_cast<int>(index(s));
  return -1;
}

// Each slot's bone runs to the next present slot down its chain (spine slots may be skipped; a
// limb's are required, but for shoulders and toes).
void link_chains(RigSlots& slots) {
  auto set_bone = [&](Slot s, int child) {
    if (present(slots, s) && child >= 0) slots.bone[index(s)] = slots.rest_pos[child] - slots.rest_pos[index(s)];
  };
  set_bone(Slot::hips, first_present(slots, {Slot::spine}));
  set_bone(Slot::spine, first_present(slots, {Slot::chest, Slot::neck, Slot::head}));
  set_bone(Slot::chest, first_present(slots, {Slot::neck, Slot::head}));
  set_bone(Slot::neck, first_present(slots, {Slot::head}));
  for (int side = 0; side < 2; ++side) {
    for (auto [from, to] : {std::pair{Slot::leftShoulder, Slot::leftUpperArm}, std::pair{Slot::leftUpperArm, Slot::leftLowerArm},
                            std::pair{Slot::leftLowerArm, Slot::leftHand}, std::pair{Slot::leftUpperLeg, Slot::leftLowerLeg},
                            std::pair{Slot::leftLowerLeg, Slot::leftFoot}})
      set_bone(side_slot(from, side), static_cast<int>(side_index(to, side)));
    if (present(slots, side_slot(Slot::leftToes, side)))
      set_bone(side_slot(Slot::leftFoot, side), static_cast<int>(side_index(Slot::leftToes, side)));
  }
}

void measure_limbs(const RigSlots& slots, std::array<RigSide, 2>& sides) {
  for (int side = 0; side < 2; ++side) {
    sides[side].upper_arm = glm::length(slots.bone[side_index(Slot::leftUpperArm, side)]);
    sides[side].forearm = glm::length(slots.bone[side_index(Slot::leftLowerArm, side)]);
    sides[side].thigh = glm::length(slots.bone[side_index(Slot::leftUpperLeg, side)]);
    sides[side].shin = glm::length(slots.bone[side_index(Slot::leftLowerLeg, side)]);
  }
}

// Hips to the neck's base (the head without a neck): how far the torso leans and drops scale with it.
float torso_length(const RigSlots& slots) {
  const int top = first_present(slots, {Slot::neck, Slot::head});
  return glm::length(slots.rest_pos[top] - slots.rest_pos[index(Slot::hips)]);
}

// Hips to head: the size that the tolerances below scale with.
float body_length(const RigSlots& slots) {
  return glm::length(slots.rest_pos[index(Slot::head)] - slots.rest_pos[index(Slot::hips)]);
}

// The solver divides by these: a zero-length body, arm or leg bone makes the rig unusable.
bool limbs_have_length(const RigSlots& slots, const std::array<RigSide, 2>& s) {
  const float body_len = body_length(slots);
  return body_len > 1e-6f && s[0].upper_arm > 0 && s[0].forearm > 0 && s[1].upper_arm > 0 && s[1].forearm > 0 &&
         s[0].thigh > 0 && s[0].shin > 0 && s[1].thigh > 0 && s[1].shin > 0;
}

// ---- 5. the floor and the eyes ----------------------------------------------------------------

float lowest_foot(const RigSlots& slots) {
  float low = std::min(slots.rest_pos[index(Slot::leftFoot)].y, slots.rest_pos[index(Slot::rightFoot)].y);
  for (Slot s : {Slot::leftToes, Slot::rightToes})
    if (present(slots, s)) low = std::min(low, slots.rest_pos[index(s)].y);
  return low;
}

struct VerticalExtent {
  float low = 0.0f, high = 0.0f;
  bool from_bounds = false;   // the mesh bounds (else the joints)
};

// The body-frame height range of the mesh bounds' corners, else of every node (starting from the
// lowest foot and the head joint).
VerticalExtent vertical_extent(const Skeleton& skeleton, const quat& align, const RigSlots& slots, float foot) {
  VerticalExtent e{foot, slots.rest_pos[index(Slot::head)].y, false};
  if (skeleton.bounds.valid) {
    const Bounds& b = skeleton.bounds;
    float lo = 1e30f, hi = -1e30f;
    for (int c = 0; c < 8; ++c) {
      vec3 p((c & 1) ? b.max.x : b.min.x, (c & 2) ? b.max.y : b.min.y, (c & 4) ? b.max.z : b.min.z);
      float y = (align * p).y;
      lo = std::min(lo, y);
      hi = std::max(hi, y);
    }
    return {std::min(foot, lo), hi, true};
  }
  for (const auto& sn : skeleton.nodes) {
    float y = (align * sn.world_position()).y;
    e.low = std::min(e.low, y);
    e.high = std::max(e.high, y);
  }
  return e;
}

// The floor is the lowest point of the mesh bounds (or of the joints), but never far below the
// feet (a long cape or a stand under the model); the eyes sit forward and up of the head joint,
// by the head's size (the height above the head joint, within sane limits of the body length).
void place_floor_and_eyes(const Skeleton& skeleton, const std::array<RigSide, 2>& sides, RigSlots& slots, RigBody& body) {
  const float foot = lowest_foot(slots);
  const VerticalExtent extent = vertical_extent(skeleton, body.align, slots, foot);
  const float leg_len = 0.5f * (sides[0].thigh + sides[0].shin + sides[1].thigh + sides[1].shin);
  body.floor_y = std::max(extent.low, foot - 0.25f * leg_len);
  const float body_len = body_length(slots);
  const float head_y = slots.rest_pos[index(Slot::head)].y;
  float head_len = std::clamp(extent.high - head_y, 0.12f * body_len, 0.45f * body_len);
  if (!extent.from_bounds && extent.high - head_y < 0.12f * body_len) head_len = 0.3f * body_len;
  body.eye_offset = vec3(0.0f, 0.45f * head_len, -0.45f * head_len);
  body.eye_height = head_y + body.eye_offset.y - body.floor_y;
  slots.bone[index(Slot::head)] = body.eye_offset;
}

// ---- 6. hands, hinges, feet -------------------------------------------------------------------

struct HandGeometry {
  const Skeleton& skeleton;
  const HumanoidMap& map;
  quat align;
  vec3 hand;     // the rest wrist, body frame
  float tiny;    // shorter than this is "on the wrist"
  vec3 from_hand(int n) const { return align * skeleton.nodes[n].world_position() - hand; }
  bool valid_node(int n) const { return n >= 0 && n < static_cast<int>(skeleton.nodes.size()); }
};

// Where the fingers point: the mean of the finger slots (thumb excluded), else of every descendant
// of the hand; the forearm's direction when nothing points forward of the wrist (a helper
// pointing back is no finger).
vec3 fingers_direction(const HandGeometry& h, int side, int hand_node, const vec3& forearm) {
  vec3 sum(0.0f);
  int count = 0;
  auto add = [&](const vec3& d) {
    if (glm::length(d) >= h.tiny) {
      sum += glm::normalize(d);
      ++count;
    }
  };
  for (int f = 1; f < 5; ++f) {
    int fn = h.map.nodes[side_index(Slot::leftThumb, side) + f];
    if (!h.valid_node(fn)) continue;
    vec3 d = h.from_hand(fn);
    if (glm::length(d) < h.tiny)  // a knuckle on the wrist: use its chain's far end
      for (int c : h.skeleton.descendants(fn)) d = h.from_hand(c);
    add(d);
  }
  if (count == 0 && hand_node >= 0)  // no hand bone: the forearm's way is the fingers'
    for (int c : h.skeleton.descendants(hand_node)) add(h.from_hand(c));
  vec3 fingers = count > 0 ? safe_normalize(sum, forearm) : forearm;
  if (glm::dot(fingers, forearm) < 0.0f) fingers = forearm;
  return fingers;
}

// The thumb's side of the hand, across the fingers: the thumb's chain, else the body's forward.
vec3 thumb_direction(const HandGeometry& h, int side, const vec3& fingers) {
  vec3 thumb(0.0f);
  int tn = h.map.nodes[side_index(Slot::leftThumb, side)];
  if (h.valid_node(tn)) {
    vec3 d = h.from_hand(tn);
    for (int c : h.skeleton.descendants(tn)) d += h.from_hand(c);
    thumb = across(d, fingers);
  }
  if (glm::length(thumb) < h.tiny) thumb = across(vec3(0, 0, -1), fingers);
  if (glm::length(thumb) < 1e-4f) thumb = vec3(0, 1, 0) - fingers * fingers.y;
  return glm::normalize(thumb);
}

// The controller frame of the rest hand (RigSide::hand_frame): -Z along the fingers, +Y the thumb.
quat hand_frame(const Skeleton& skeleton, const HumanoidMap& map, const IkRig& rig, int side) {
  const size_t ha = side_index(Slot::leftHand, side);
  const HandGeometry h{skeleton, map, rig.body.align, rig.slots.rest_pos[ha], 1e-3f * body_length(rig.slots)};
  const vec3 forearm = glm::normalize(rig.slots.bone[side_index(Slot::leftLowerArm, side)]);
  const vec3 fingers = fingers_direction(h, side, rig.slots.node[ha], forearm);
  const vec3 z = -fingers, y = thumb_direction(h, side, fingers), x = glm::cross(y, z);
  return glm::normalize(glm::quat_cast(glm::mat3(x, y, z)));
}

// Elbow: flexion moves the forearm toward the front in a straight rest arm; a bent rest arm shows
// its own bend.
vec3 elbow_hinge(const RigSlots& slots, int side) {
  const vec3 upper = glm::normalize(slots.bone[side_index(Slot::leftUpperArm, side)]);
  const vec3 forearm = glm::normalize(slots.bone[side_index(Slot::leftLowerArm, side)]);
  vec3 flex = across(forearm, upper);
  if (glm::length(flex) < 0.05f) flex = across(vec3(0, 0, -1), upper);
  if (glm::length(flex) < 1e-4f) flex = vec3(0, 1, 0) - upper * upper.y;
  return glm::normalize(glm::cross(upper, glm::normalize(flex)));
}

// Knee: the shin flexes backward (a rest knee bent forward is no bend to follow).
vec3 knee_hinge(const RigSlots& slots, int side) {
  const vec3 thigh = glm::normalize(slots.bone[side_index(Slot::leftUpperLeg, side)]);
  const vec3 shin = glm::normalize(slots.bone[side_index(Slot::leftLowerLeg, side)]);
  vec3 kflex = across(shin, thigh);
  if (glm::length(kflex) < 0.05f || glm::dot(kflex, vec3(0, 0, 1)) < 0.0f) kflex = across(vec3(0, 0, 1), thigh);
  if (glm::length(kflex) < 1e-4f) kflex = vec3(0, 1, 0) - thigh * thigh.y;
  return glm::normalize(glm::cross(thigh, glm::normalize(kflex)));
}

// Standing feet: under the hip joints (a spread-legged rest pose is no stance), at the rest foot's
// forward offset; the hips' standing height: the legs straight (up to the solver's soft reach)
// above the ankles, the lower of the two sides.
void place_stance(const RigSlots& slots, std::array<RigSide, 2>& sides, RigBody& body) {
  const vec3 hips = slots.rest_pos[index(Slot::hips)];
  for (int side = 0; side < 2; ++side) {
    RigSide& s = sides[side];
    const vec3 foot = slots.rest_pos[side_index(Slot::leftFoot, side)];
    s.ankle_height = foot.y - body.floor_y;
    const vec3 hip_joint = slots.rest_pos[side_index(Slot::leftUpperLeg, side)] - hips;
    s.stance = vec3(1.1f * hip_joint.x, 0.0f, (foot - hips).z);
    float stand = s.ankle_height + 0.98f * (s.thigh + s.shin) - hip_joint.y;
    body.hips_stand = side == 0 ? stand : std::min(body.hips_stand, stand);
  }
}

// ---- 7. bone directions, planar limbs ---------------------------------------------------------

void normalise_bones(RigSlots& slots) {
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    const float l = glm::length(slots.bone[i]);
    slots.bone_dir[i] = l > 1e-12f ? slots.bone[i] / l : vec3(0.0f);
  }
}

bool in_plane(const vec3& a, const vec3& b, const vec3& normal) {
  return std::abs(glm::dot(a, normal)) < 1e-5f && std::abs(glm::dot(b, normal)) < 1e-5f;
}

void mark_planar_limbs(const RigSlots& slots, std::array<RigSide, 2>& sides) {
  for (int side = 0; side < 2; ++side) {
    auto dir = [&](Slot left) { return slots.bone_dir[side_index(left, side)]; };
    sides[side].arm_planar = in_plane(dir(Slot::leftUpperArm), dir(Slot::leftLowerArm), sides[side].elbow_hinge);
    sides[side].leg_planar = in_plane(dir(Slot::leftUpperLeg), dir(Slot::leftLowerLeg), sides[side].knee_hinge);
  }
}

}  // namespace

IkRig::IkRig(const Skeleton& skeleton, const HumanoidMap& map) : IkRig(build_ik_rig(skeleton, map)) {}

IkRig build_ik_rig(const Skeleton& skeleton, const HumanoidMap& map) {
  IkRig rig;
  // 1. The map must be a humanoid with every required slot on a real node.
  if (!take_slot_nodes(skeleton, map, rig)) return rig;
  // 2. Body frame from the map's facing and up.
  rig.body.align = body_alignment(skeleton, map, rig.slots);
  // 3. The rest pose in the body frame, per slot.
  measure_rest_pose(skeleton, rig.body.align, rig.slots);
  place_missing_wrists(skeleton, map, rig.body.align, rig.slots, rig.sides);
  rig.body.hips_parent_inverse = hips_parent_inverse(skeleton, rig.slots);
  // 4. Chains: bones between the present slots, limb and torso lengths.
  link_chains(rig.slots);
  measure_limbs(rig.slots, rig.sides);
  rig.body.torso_length = torso_length(rig.slots);
  if (!limbs_have_length(rig.slots, rig.sides)) {
    rig.failure = "degenerate rest pose: a required bone has zero length";
    return rig;
  }
  // 5. Floor and eyes.
  place_floor_and_eyes(skeleton, rig.sides, rig.slots, rig.body);
  // 6. Hands (the controller frame), elbow and knee hinges, the standing feet and hips.
  for (int side = 0; side < 2; ++side) {
    rig.sides[side].hand_frame = hand_frame(skeleton, map, rig, side);
    rig.sides[side].elbow_hinge = elbow_hinge(rig.slots, side);
    rig.sides[side].knee_hinge = knee_hinge(rig.slots, side);
  }
  place_stance(rig.slots, rig.sides, rig.body);
  // 7. Unit bone directions, and which limbs bend in their hinge's plane.
  normalise_bones(rig.slots);
  mark_planar_limbs(rig.slots, rig.sides);
  if (!(rig.body.eye_height > 0.0f)) {
    rig.failure = "degenerate rest pose: the eyes are not above the floor";
    return rig;
  }
  rig.usable = true;
  return rig;
}

}  // namespace embody
