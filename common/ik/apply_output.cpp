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
    if (slot_of[i] >= 0) {
      Transform t = node.rest;
      t.rotation = out.local_rotation[slot_of[i]];
      if (slot_of[i] == static_cast<int>(index(Slot::hips))) t.translation = out.hips_translation;
      local = t.matrix();
    }
    world[i] = (node.parent >= 0 ? world[node.parent] : root) * local;
    done[i] = 1;
    for (int c : node.children)
      if (c >= 0 && static_cast<size_t>(c) < n && !done[c]) stack.push_back(c);
  }
}

vec3 wrist_position(const IkRig& rig, const std::vector<mat4>& world, int side) {
  const int hand = rig.slots.node[side_index(Slot::leftHand, side)];
  if (hand >= 0) return vec3(world[hand][3]);
  const int forearm = rig.slots.node[side_index(Slot::leftLowerArm, side)];
  return vec3(world[forearm] * glm::vec4(rig.sides[side].wrist_in_forearm, 1.0f));
}

}  // namespace embody
