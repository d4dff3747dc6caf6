#include <embody/recognize/rig_graph.hpp>

#include <algorithm>

namespace embody {

RigGraph::RigGraph(const Skeleton& skeleton) : sk(skeleton) {
  const size_t n = sk.nodes.size();
  names.reserve(n);
  for (const auto& node : sk.nodes) names.push_back(analyze_bone_name(node.name));
  for (const auto& s : sk.skins) has_skin = has_skin || !s.joints.empty();
  bool any_joint = false;
  for (const auto& node : sk.nodes) any_joint = any_joint || node.is_joint;

  member.assign(n, 0);
  cut.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    member[i] = any_joint ? sk.nodes[i].is_joint : (sk.nodes[i].mesh < 0);
    BoneRole r = names[i].role;
    cut[i] = r == BoneRole::accessory || r == BoneRole::control || r == BoneRole::socket;
  }

  // Kids: the nearest member descendants, skipping non-member nodes in between; cut ones dropped.
  kids.assign(n, {});
  for (size_t i = 0; i < n; ++i) {
    std::vector<int> stack(sk.nodes[i].children.rbegin(), sk.nodes[i].children.rend());
    while (!stack.empty()) {
      int c = stack.back();
      stack.pop_back();
      if (member[c]) {
        if (!cut[c]) kids[i].push_back(c);
        continue;
      }
      for (auto it = sk.nodes[c].children.rbegin(); it != sk.nodes[c].children.rend(); ++it) stack.push_back(*it);
    }
  }

  Bounds box;
  for (size_t i = 0; i < n; ++i)
    if (member[i]) box.add(pos(static_cast<int>(i)));
  scale = std::max(glm::length(box.size()), 1e-6f);

  // Reach and count bottom-up: deepest nodes first.
  std::vector<int> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return sk.nodes[a].depth > sk.nodes[b].depth; });
  reach.assign(n, 0.0f);
  count.assign(n, 0);
  for (int i : order) {
    float r = 0.0f;
    int c = member[i] ? 1 : 0;
    for (int k : kids[i]) {
      r = std::max(r, dist(i, k) + reach[k]);
      c += count[k];
    }
    reach[i] = r;
    count[i] = c;
  }

  // Pickable: member, a body role, not an unweighted leaf (an end marker; but a leaf that carries a
  // mesh node is a bone moving a rigid part: robots, armour), not a leaf that sits on its parent
  // (a weighted duplicate helper such as Hips_00_0).
  pickable.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    if (!member[i] || cut[i] || names[i].role != BoneRole::body) continue;
    const auto& node = sk.nodes[i];
    bool leaf = kids[i].empty();
    bool carries_mesh = std::any_of(node.children.begin(), node.children.end(), [&](int c) { return sk.nodes[c].mesh >= 0; });
    if (leaf && node.is_joint && node.weighted == 0 && !carries_mesh) continue;
    // (A BVH joint at its parent's place keeps its length in an End Site child: not a duplicate.)
    if (leaf && node.children.empty() && node.parent >= 0 &&
        glm::length(pos(static_cast<int>(i)) - pos(node.parent)) < 1e-4f * scale)
      continue;
    pickable[i] = 1;
  }
}

float RigGraph::dist(int a, int b) const { return glm::length(pos(a) - pos(b)); }

float RigGraph::branch_reach(int n, int c) const { return dist(n, c) + reach[c]; }

std::vector<int> RigGraph::kids_by_reach(int n) const {
  std::vector<int> out = kids[n];
  std::stable_sort(out.begin(), out.end(), [&](int a, int b) {
    float ra = branch_reach(n, a), rb = branch_reach(n, b);
    if (ra != rb) return ra > rb;
    return count[a] > count[b];
  });
  return out;
}

std::vector<int> RigGraph::main_chain(int n) const {
  std::vector<int> out{n};
  while (!kids[n].empty()) {
    n = kids_by_reach(n).front();
    out.push_back(n);
  }
  return out;
}

std::vector<int> RigGraph::path(int from, int to) const {
  std::vector<int> up;
  for (int i = to; i >= 0; i = sk.nodes[i].parent) {
    if (member[i] || i == from) up.push_back(i);
    if (i == from) {
      std::reverse(up.begin(), up.end());
      return up;
    }
  }
  return {};
}

std::vector<int> RigGraph::subtree(int n) const {
  std::vector<int> out;
  std::vector<int> stack(kids[n].rbegin(), kids[n].rend());
  while (!stack.empty()) {
    int c = stack.back();
    stack.pop_back();
    out.push_back(c);
    for (auto it = kids[c].rbegin(); it != kids[c].rend(); ++it) stack.push_back(*it);
  }
  return out;
}

}  // namespace embody
