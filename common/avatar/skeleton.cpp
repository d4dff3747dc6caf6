#include <embody/avatar/skeleton.hpp>

namespace embody {

void Bounds::add(const vec3& p) {
  if (!valid) {
    min = max = p;
    valid = true;
    return;
  }
  min = glm::min(min, p);
  max = glm::max(max, p);
}

size_t Skeleton::joint_count() const {
  size_t n = 0;
  for (const auto& node : nodes) n += node.is_joint ? 1 : 0;
  return n;
}

bool Skeleton::is_ancestor(int ancestor, int node) const {
  for (int i = node; i >= 0; i = nodes[i].parent)
    if (i == ancestor) return true;
  return false;
}

std::vector<int> Skeleton::descendants(int node) const {
  std::vector<int> out;
  std::vector<int> stack(nodes[node].children.rbegin(), nodes[node].children.rend());
  while (!stack.empty()) {
    int n = stack.back();
    stack.pop_back();
    out.push_back(n);
    for (auto it = nodes[n].children.rbegin(); it != nodes[n].children.rend(); ++it) stack.push_back(*it);
  }
  return out;
}

void Skeleton::update_world() {
  // The loader has already refused cycles, so walking down from each parentless node visits all.
  std::vector<int> stack;
  for (size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].parent < 0) stack.push_back(static_cast<int>(i));
  while (!stack.empty()) {
    int n = stack.back();
    stack.pop_back();
    auto& node = nodes[n];
    if (node.parent < 0) {
      node.rest_world = node.rest_local;
      node.depth = 0;
    } else {
      node.rest_world = nodes[node.parent].rest_world * node.rest_local;
      node.depth = nodes[node.parent].depth + 1;
    }
    for (int c : node.children) stack.push_back(c);
  }
}

}  // namespace embody
