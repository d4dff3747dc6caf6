#include <embody/ik/apply_output.hpp>

namespace embody {

void apply_ik_output(const Skeleton& skeleton, const IkRig& rig, const IkOutput& out, std::vector<mat4>& world) {
  const size_t n = skeleton.nodes.size();
  world.assign(n, mat4(1.0f));
  std::vector<int> slot_of(n, -1);
  for (size_t s = 0; s < kBodySlotCount; ++s)
    if (rig.slots.node[s] >= 0 && static_cast<size_t>(rig.slots.node[s]) < n) slot_of[rig.slots.node[s]] = static_cast<int>(s);
  Transform place;
  place.translation = out.root_position;
  place.rotation = out.root_rotation;
  place.scale = vec3(out.scale);
  const mat4 root = place.matrix();
  std::vector<float> stretch;
  arm_stretch_factors(skeleton, rig, out.arm_stretch, stretch);
  std::vector<char> done(n, 0);
  // Parents before children: walk from each parentless node.
  std::vector<int> stack;
  for (size_t i = 0; i < n; ++i)
    if (skeleton.nodes[i].parent < 0) stack.push_back(static_cast<int>(i));
  while (!stack.empty()) {
    int i = stack.back();
    stack.pop_back();
    const SkeletonNode& node = skeleton.nodes[i];
    mat4 local = node.rest_local;
    if (slot_of[i] >= 0 || stretch[i] != 1.0f) {
      Transform t = node.rest;
      t.translation *= stretch[i];
      if (slot_of[i] >= 0) t.rotation = out.local_rotation[slot_of[i]];
      if (slot_of[i] == static_cast<int>(index(Slot::hips))) t.translation = out.hips_translation;
      local = t.matrix();
    }
    world[i] = (node.parent >= 0 ? world[node.parent] : root) * local;
    done[i] = 1;
    for (int c : node.children)
      if (c >= 0 && static_cast<size_t>(c) < n && !done[c]) stack.push_back(c);
  }
}

vec3 wrist_position(const IkRig& rig, const std::vector<mat4>& world, int side, float stretch) {
  const int hand = rig.slots.node[side_index(Slot::leftHand, side)];
  if (hand >= 0) return vec3(world[hand][3]);
  const int forearm = rig.slots.node[side_index(Slot::leftLowerArm, side)];
  return vec3(world[forearm] * glm::vec4(rig.sides[side].wrist_in_forearm * stretch, 1.0f));
}

void arm_stretch_factors(const Skeleton& skeleton, const IkRig& rig, const std::array<float, 2>& stretch,
                         std::vector<float>& factors) {
  const int n = static_cast<int>(skeleton.nodes.size());
  factors.assign(n, 1.0f);
  for (int side = 0; side < 2; ++side) {
    if (stretch[side] == 1.0f) continue;
    const int top = rig.node(side_slot(Slot::leftUpperArm, side));
    const int hand = rig.node(side_slot(Slot::leftHand, side));
    // The chain, walked up from its last node: the hand's parent, else the lower arm.
    int node = hand >= 0 ? skeleton.nodes[hand].parent : rig.node(side_slot(Slot::leftLowerArm, side));
    if (top < 0 || node < 0 || !(node == top || skeleton.is_ancestor(top, node))) continue;
    for (int guard = 0; node >= 0 && node < n && guard < n; ++guard) {
      for (int c : skeleton.nodes[node].children)
        if (c >= 0 && c < n) factors[c] = stretch[side];
      if (node == top) break;
      node = skeleton.nodes[node].parent;
    }
  }
}

}  // namespace embody
