// Rigs built in memory for classifier tests: bones from world rest positions (metres, Y up,
// facing +Z, the avatar's left at +X), every bone a weighted skin joint unless a test says
// otherwise; a DAZ Genesis-style body (genesis_like) to start variants from.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody::test {

struct Bone {
  std::string name;
  std::string parent;  // "" for the root
  vec3 world;          // rest position, metres, Y up, facing +Z (left = +X)
};

// A skinned skeleton from world positions (no rotations); every bone a weighted joint.
inline Skeleton build(const std::vector<Bone>& bones) {
  Skeleton sk;
  std::map<std::string, int> id;
  SkeletonSkin skin;
  for (const auto& b : bones) {
    SkeletonNode n;
    n.name = b.name;
    n.is_joint = true;
    n.weighted = 1;
    n.skin = -1;
    int i = static_cast<int>(sk.nodes.size());
    id[b.name] = i;
    vec3 parent_world(0.0f);
    if (!b.parent.empty()) {
      n.parent = id.at(b.parent);
      sk.nodes[n.parent].children.push_back(i);
      parent_world = bones[n.parent].world;
    } else {
      sk.roots.push_back(i);
    }
    n.rest.translation = b.world - parent_world;
    n.rest_local = n.rest.matrix();
    sk.nodes.push_back(n);
    skin.joints.push_back(i);
  }
  sk.skins.push_back(skin);
  sk.update_world();
  for (const auto& n : sk.nodes) sk.bounds.add(n.world_position());
  sk.bounds.add(vec3(0, 1.75f, 0));
  sk.height = sk.bounds.size().y;
  return sk;
}

// One side of the body at x = +s (left) or -s (right), names from `nm` ("%" becomes the side).
inline void add_side(std::vector<Bone>& v, float s, const std::map<std::string, std::string>& nm, const std::string& side,
              const std::string& pelvis, const std::string& chest) {
  auto n = [&](const std::string& key) {
    std::string out = nm.at(key);
    auto p = out.find('%');
    if (p != std::string::npos) out.replace(p, 1, side);
    return out;
  };
  v.push_back({n("thigh"), pelvis, {s * 0.09f, 0.95f, 0.0f}});
  v.push_back({n("calf"), n("thigh"), {s * 0.09f, 0.52f, 0.01f}});
  v.push_back({n("foot"), n("calf"), {s * 0.09f, 0.08f, -0.02f}});
  v.push_back({n("toes"), n("foot"), {s * 0.09f, 0.01f, 0.12f}});
  v.push_back({n("collar"), chest, {s * 0.03f, 1.45f, 0.0f}});
  v.push_back({n("upper"), n("collar"), {s * 0.15f, 1.45f, 0.0f}});
  v.push_back({n("upper_twist"), n("upper"), {s * 0.28f, 1.45f, 0.0f}});
  v.push_back({n("lower"), n("upper_twist"), {s * 0.42f, 1.45f, 0.0f}});
  v.push_back({n("lower_twist"), n("lower"), {s * 0.55f, 1.45f, 0.0f}});
  v.push_back({n("hand"), n("lower_twist"), {s * 0.68f, 1.45f, 0.0f}});
  const char* fingers[] = {"thumb", "index", "middle", "ring", "little"};
  const float z[] = {0.05f, 0.025f, 0.0f, -0.02f, -0.04f};
  for (int f = 0; f < 5; ++f) {
    float x = f == 0 ? 0.71f : 0.76f;
    v.push_back({n(fingers[f]), n("hand"), {s * x, f == 0 ? 1.43f : 1.45f, z[f]}});
    v.push_back({n(fingers[f]) + "_2", n(fingers[f]), {s * (x + 0.03f), f == 0 ? 1.42f : 1.45f, z[f]}});
  }
}

inline Skeleton genesis_like(const std::map<std::string, std::string>& nm) {
  std::vector<Bone> v = {
      {nm.at("hip"), "", {0.0f, 1.0f, 0.0f}},
      {nm.at("pelvis"), nm.at("hip"), {0.0f, 0.98f, 0.0f}},
      {nm.at("spine"), nm.at("hip"), {0.0f, 1.06f, 0.0f}},
      {nm.at("spine2"), nm.at("spine"), {0.0f, 1.18f, 0.0f}},
      {nm.at("chest"), nm.at("spine2"), {0.0f, 1.32f, 0.0f}},
      {nm.at("neck"), nm.at("chest"), {0.0f, 1.5f, 0.0f}},
      {nm.at("head"), nm.at("neck"), {0.0f, 1.6f, 0.01f}},
      {nm.at("head") + "_end", nm.at("head"), {0.0f, 1.75f, 0.01f}},
  };
  add_side(v, 1.0f, nm, nm.at("left"), nm.at("pelvis"), nm.at("chest"));
  add_side(v, -1.0f, nm, nm.at("right"), nm.at("pelvis"), nm.at("chest"));
  Skeleton sk = build(v);
  sk.nodes[7].weighted = 0;  // the head's end bone
  return sk;
}

inline const std::map<std::string, std::string> kDaz = {
    {"hip", "hip"}, {"pelvis", "pelvis"}, {"spine", "abdomenLower"}, {"spine2", "abdomenUpper"},
    {"chest", "chestUpper"}, {"neck", "neckLower"}, {"head", "head"}, {"left", "l"}, {"right", "r"},
    {"thigh", "%ThighBend"}, {"calf", "%Shin"}, {"foot", "%Foot"}, {"toes", "%Toe"}, {"collar", "%Collar"},
    {"upper", "%ShldrBend"}, {"upper_twist", "%ShldrTwist"}, {"lower", "%ForearmBend"},
    {"lower_twist", "%ForearmTwist"}, {"hand", "%Hand"}, {"thumb", "%Thumb1"}, {"index", "%Index1"},
    {"middle", "%Mid1"}, {"ring", "%Ring1"}, {"little", "%Pinky1"}};

// The name of the node a slot holds, "-" when the slot is empty.
inline std::string name_at(const Skeleton& sk, const HumanoidMap& m, Slot s) {
  return m.has(s) ? sk.nodes[m.node(s)].name : "-";
}

}  // namespace embody::test
