// Pieces of the `full` classifier shared by its steps (classifier_full.cpp) and the shape tests
// they call: torso_splits.cpp (pelvis, chest, head), limbs.cpp (arms, legs), fingers.cpp.
// Internal to common/recognize, not part of the public interface.
#pragma once

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <vector>

#include <embody/recognize/classifier_internal.hpp>

namespace embody::detail {

using Parts = std::initializer_list<BonePart>;

inline bool part_in(const RigGraph& g, int n, Parts parts) {
  return std::find(parts.begin(), parts.end(), g.names[n].part) != parts.end();
}

inline std::vector<int> pickable_only(const RigGraph& g, const std::vector<int>& chain) {
  std::vector<int> out;
  for (int n : chain)
    if (g.pickable[n]) out.push_back(n);
  return out;
}

// First index >= from whose name is one of `parts`; -1 when none.
inline int find_named(const RigGraph& g, const std::vector<int>& chain, size_t from, Parts parts, size_t until = SIZE_MAX) {
  for (size_t i = from; i < chain.size() && i < until; ++i)
    if (part_in(g, chain[i], parts)) return static_cast<int>(i);
  return -1;
}

// The side most names along a chain state (none when they do not agree or say nothing).
inline NameSide chain_side(const RigGraph& g, const std::vector<int>& chain) {
  int l = 0, r = 0;
  for (int n : chain) {
    l += g.names[n].side == NameSide::left;
    r += g.names[n].side == NameSide::right;
  }
  return l > r ? NameSide::left : r > l ? NameSide::right : NameSide::none;
}

// How many of the first few bones of a branch carry one of `parts` in their names.
inline int named_in_branch(const RigGraph& g, int root, Parts parts, int depth_limit) {
  int hits = 0, seen = 0;
  for (int n : g.main_chain(root)) {
    if (seen++ >= depth_limit) break;
    hits += part_in(g, n, parts);
  }
  return hits;
}

inline float height_of(const RigGraph& g, int n, const vec3& up) { return glm::dot(g.pos(n), up); }

constexpr std::initializer_list<BonePart> kSpineWords = {BonePart::spine, BonePart::chest, BonePart::neck,
                                                         BonePart::head};
constexpr std::initializer_list<BonePart> kLegWords = {BonePart::thigh, BonePart::leg, BonePart::calf,
                                                       BonePart::foot, BonePart::hip_bone};
constexpr std::initializer_list<BonePart> kArmWords = {BonePart::shoulder, BonePart::upper_arm,
                                                       BonePart::lower_arm, BonePart::hand};

struct PelvisSplit {
  int node = -1, spine = -1;
  int legs[2] = {-1, -1};
  vec3 up{0, 1, 0};    // the up it was found with
  bool grounded = false;  // both legs reach the lowest point of the body
  bool hips_beside = false;  // the legs hang beside `spine` (from a floor root): that bone is the hips
  float down = 0.0f;      // how straight down the legs point along `up` (1: straight)
  float score = 0.0f;  // the shortest of the three branches
};

struct ChestSplit {
  int node = -1, head = -1;
  int arms[2] = {-1, -1};
  float score = 0.0f;
};

struct Arm {
  int shoulder = -1, upper = -1, lower = -1, hand = -1;
  std::vector<int> chain;  // pickable, root first
};

struct Leg {
  int thigh = -1, calf = -1, foot = -1, toes = -1;
  std::vector<int> chain;
};

// torso_splits.cpp
std::optional<PelvisSplit> pelvis_split(const RigGraph& g, int n, const std::optional<vec3>& up, int via = -1);
bool better_split(const PelvisSplit& a, const PelvisSplit& b);
std::optional<ChestSplit> chest_split(const RigGraph& g, int n, const vec3& up);
int head_on_path(const RigGraph& g, int chest, const std::vector<int>& p);

// limbs.cpp
Arm find_arm(const RigGraph& g, int root);
Leg find_leg(const RigGraph& g, int root, const vec3& up);
int foot_from_end(const RigGraph& g, int thigh, int calf, const vec3& up, const std::vector<int>& used);

// fingers.cpp: writes the five finger slots of one hand.
void find_fingers(const RigGraph& g, int hand, bool left, HumanoidMap& m);
// The hand, or the forearm the fingers hang from when the arm has no hand bone; -1 without either.
int finger_base(const RigGraph& g, const HumanoidMap& m, bool left);

}  // namespace embody::detail
