// Variants of a loaded avatar made in memory by editing its Skeleton: what other tool chains do
// to the same rig (names that say nothing, mirrored names, a turned or scaled model, wrappers).
// Node indices stay the same, so the original labels still apply.
#pragma once

#include <cctype>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <embody/avatar/skeleton.hpp>

namespace embody::test {

// Every node named "Bone.###" (its index); the VRM map (names by another route) dropped.
inline Skeleton with_meaningless_names(Skeleton sk) {
  for (size_t i = 0; i < sk.nodes.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "Bone.%03zu", i);
    sk.nodes[i].name = buf;
  }
  sk.vrm.reset();
  return sk;
}

// Left and right swapped in every name (Left/Right, L/R, l/r, 左/右 as words, camelCase
// included) and in the VRM map: names that lie about the side.
inline std::string swap_side_words(const std::string& name) {
  static const std::vector<std::pair<std::string, std::string>> kWords = {
      {"Left", "Right"}, {"left", "right"}, {"LEFT", "RIGHT"}, {"L", "R"}, {"l", "r"}};
  std::string out;
  size_t i = 0;
  auto is_alpha = [](char c) { return std::isalpha(static_cast<unsigned char>(c)) != 0; };
  auto is_upper = [](char c) { return std::isupper(static_cast<unsigned char>(c)) != 0; };
  auto is_lower = [](char c) { return std::islower(static_cast<unsigned char>(c)) != 0; };
  while (i < name.size()) {
    // 左 and 右 (3 bytes each in UTF-8).
    if (name.compare(i, 3, "\xe5\xb7\xa6") == 0) { out += "\xe5\x8f\xb3"; i += 3; continue; }
    if (name.compare(i, 3, "\xe5\x8f\xb3") == 0) { out += "\xe5\xb7\xa6"; i += 3; continue; }
    if (!is_alpha(name[i])) { out += name[i++]; continue; }
    // A word: letters up to a separator, a digit, or a camelCase boundary.
    size_t j = i + 1;
    while (j < name.size() && is_alpha(name[j])) {
      if (is_upper(name[j]) && is_lower(name[j - 1])) break;
      if (is_upper(name[j - 1]) && is_upper(name[j]) && j + 1 < name.size() && is_lower(name[j + 1])) break;
      ++j;
    }
    std::string w = name.substr(i, j - i);
    bool swapped = false;
    for (const auto& [a, b] : kWords) {
      if (w == a) { out += b; swapped = true; break; }
      if (w == b) { out += a; swapped = true; break; }
    }
    if (!swapped) out += w;
    i = j;
  }
  return out;
}

inline Skeleton with_mirrored_names(Skeleton sk) {
  for (auto& n : sk.nodes) n.name = swap_side_words(n.name);
  if (sk.vrm) {
    std::map<std::string, int> bones;
    for (const auto& [k, v] : sk.vrm->bones) {
      std::string key = k;
      if (key.rfind("left", 0) == 0) key = "right" + key.substr(4);
      else if (key.rfind("right", 0) == 0) key = "left" + key.substr(5);
      bones[key] = v;
    }
    sk.vrm->bones = std::move(bones);
  }
  return sk;
}

// Places the scene roots under new transform nodes (outermost first); bounds follow.
inline Skeleton wrapped(Skeleton sk, const std::vector<Transform>& wrappers) {
  if (wrappers.empty()) return sk;
  std::vector<int> old_roots;
  for (size_t i = 0; i < sk.nodes.size(); ++i)
    if (sk.nodes[i].parent < 0) old_roots.push_back(static_cast<int>(i));
  int parent = -1;
  mat4 net(1.0f);
  for (size_t w = 0; w < wrappers.size(); ++w) {
    SkeletonNode n;
    n.name = "Wrapper" + std::to_string(w);
    n.rest = wrappers[w];
    n.rest_local = wrappers[w].matrix();
    n.parent = parent;
    int id = static_cast<int>(sk.nodes.size());
    if (parent >= 0) sk.nodes[parent].children.push_back(id);
    sk.nodes.push_back(n);
    parent = id;
    net = net * n.rest_local;
  }
  for (int r : old_roots) {
    sk.nodes[r].parent = parent;
    sk.nodes[parent].children.push_back(r);
  }
  sk.roots = {static_cast<int>(sk.nodes.size() - wrappers.size())};
  sk.update_world();
  if (sk.bounds.valid) {
    Bounds b;
    for (int c = 0; c < 8; ++c) {
      vec3 p((c & 1) ? sk.bounds.max.x : sk.bounds.min.x, (c & 2) ? sk.bounds.max.y : sk.bounds.min.y,
             (c & 4) ? sk.bounds.max.z : sk.bounds.min.z);
      b.add(transform_point(net, p));
    }
    sk.bounds = b;
  }
  return sk;
}

inline Transform rotation_about(const vec3& axis, float degrees, const vec3& translation = vec3(0.0f)) {
  Transform t;
  t.rotation = glm::angleAxis(glm::radians(degrees), glm::normalize(axis));
  t.translation = translation;
  return t;
}

inline Skeleton turned(Skeleton sk, float degrees) { return wrapped(std::move(sk), {rotation_about({0, 1, 0}, degrees)}); }

inline Skeleton scaled(Skeleton sk, float factor) {
  Transform t;
  t.scale = vec3(factor);
  return wrapped(std::move(sk), {t});
}

// What exporters put above a model: a Z-up correction and its inverse, a moved origin, an
// identity "RootNode" (the net effect keeps the model upright).
inline Skeleton with_extra_wrappers(Skeleton sk) {
  Transform root;
  return wrapped(std::move(sk), {rotation_about({1, 0, 0}, -90.0f, {3.0f, 0.5f, -2.0f}), rotation_about({1, 0, 0}, 90.0f),
                                 root, rotation_about({0, 0, 1}, 0.0f)});
}

}  // namespace embody::test
