// The rig as the classifier walks it: which nodes belong to the rig, which may become slots, and
// how far each subtree reaches. Built once per classification from a read-only Skeleton.
#pragma once

#include <vector>

#include <embody/recognize/bone_lexicon.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

struct RigGraph {
  explicit RigGraph(const Skeleton& skeleton);

  const Skeleton& sk;
  std::vector<BoneName> names;   // per node
  std::vector<char> member;      // a joint (of a skin, or of a BVH); every mesh-less node when none is
  std::vector<char> cut;         // an accessory/control/socket subtree root: not walked for limbs
  std::vector<char> pickable;    // may be a slot value: member, a body role, not an end or duplicate
  std::vector<std::vector<int>> kids;  // nearest member descendants that are not cut
  std::vector<float> reach;      // longest path length from the node down to a leaf through kids
  std::vector<int> count;        // member nodes in the subtree through kids, the node included
  float scale = 1.0f;            // diagonal of the member joints' box (never 0)
  bool has_skin = false;

  vec3 pos(int n) const { return sk.nodes[n].world_position(); }
  float dist(int a, int b) const;
  // dist(n, c) + reach[c]: how far the branch through child c reaches from n.
  float branch_reach(int n, int c) const;
  // Kids ordered by branch reach, largest first.
  std::vector<int> kids_by_reach(int n) const;
  // From `n` down: the kid with the longest branch at every step, `n` included, to a leaf.
  std::vector<int> main_chain(int n) const;
  // From `from` down to `to` (a descendant), both included; empty when `to` is not below `from`.
  std::vector<int> path(int from, int to) const;
  // Member, not cut, descendants of n through kids (n excluded).
  std::vector<int> subtree(int n) const;
  bool is_leaf(int n) const { return kids[n].empty(); }
};

}  // namespace embody
