// Forward kinematics of a decoded snapshot entry, written from protocol/PROTOCOL.md's contract (4.2) alone (not
// from the server's code), the way a client poses a model: T(root_p) * R(root_q) * S(scale) above
// the scene roots, then every node's rest TRS except that slot nodes take the sent rotation and
// the hips node the sent translation.
#pragma once

#include <map>
#include <vector>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/skeleton.hpp>
#include <embody/protocol/snapshot_frame.hpp>

namespace embody::test {

inline std::vector<mat4> snapshot_world(const Skeleton& sk, const HumanoidMap& map, const protocol::SnapshotEntry& e) {
  std::map<int, quat> rotation;
  size_t b = 0;
  for (size_t i = 0; i < kBodySlotCount && b < e.bone_count; ++i)
    if (map.nodes[i] >= 0) {
      const auto& q = e.bones[b++];
      rotation[map.nodes[i]] = quat_xyzw(q.x, q.y, q.z, q.w);
    }
  const int hips = map.node(Slot::hips);
  Transform root;
  root.translation = vec3(e.root_position.x, e.root_position.y, e.root_position.z);
  root.rotation = quat_xyzw(e.root_rotation.x, e.root_rotation.y, e.root_rotation.z, e.root_rotation.w);
  root.scale = vec3(e.scale);
  std::vector<mat4> world(sk.nodes.size());
  std::vector<bool> done(sk.nodes.size(), false);
  // Parents first: walk from every parentless node.
  std::vector<int> stack;
  for (size_t i = 0; i < sk.nodes.size(); ++i)
    if (sk.nodes[i].parent < 0) stack.push_back(static_cast<int>(i));
  while (!stack.empty()) {
    int n = stack.back();
    stack.pop_back();
    const auto& node = sk.nodes[n];
    mat4 local = node.rest_local;
    if (rotation.count(n) || n == hips) {
      Transform t = node.rest;
      if (auto it = rotation.find(n); it != rotation.end()) t.rotation = it->second;
      if (n == hips) t.translation = vec3(e.hips_translation.x, e.hips_translation.y, e.hips_translation.z);
      local = t.matrix();
    }
    world[n] = (node.parent < 0 ? root.matrix() : world[node.parent]) * local;
    for (int c : node.children) stack.push_back(c);
  }
  return world;
}

}  // namespace embody::test
