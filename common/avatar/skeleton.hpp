// The avatar as the server sees it: the glTF node tree with its rest pose, skins and bounds.
// Built once per file by the loader; read-only afterwards (the classifier and IK only read it).
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <embody/avatar/math.hpp>

namespace embody {

struct SkeletonNode {
  std::string name;
  int parent = -1;              // -1: a scene root (or a node outside every scene)
  std::vector<int> children;    // glTF node indices
  Transform rest;               // local rest TRS (decomposed when the file gave a matrix)
  mat4 rest_local{1.0f};        // local rest matrix exactly as the file gave it
  mat4 rest_world{1.0f};        // rest_local of every ancestor, root first
  bool from_matrix = false;     // the file gave `matrix` instead of TRS
  bool is_joint = false;        // listed in some skin's joints
  int mesh = -1;                // glTF mesh index, -1 absent
  int skin = -1;                // glTF skin index, -1 absent
  int weighted = -1;            // 1: some vertex has weight on it, 0: none, -1: unknown (Draco)
  int depth = 0;                // 0 for roots

  vec3 world_position() const { return vec3(rest_world[3]); }
};

struct SkeletonSkin {
  std::string name;
  std::vector<int> joints;      // glTF node indices
  std::vector<mat4> inverse_binds;  // one per joint as the file gives them; empty: none given,
                                    // or in a meshopt-compressed bufferView (never decoded)
  int skeleton = -1;            // the skin's declared skeleton root, -1 absent
};

struct Bounds {
  vec3 min{0.0f};
  vec3 max{0.0f};
  bool valid = false;

  void add(const vec3& p);
  vec3 size() const { return valid ? max - min : vec3(0.0f); }
};

// A VRM humanoid bone map kept as the file states it (VRM 0.x `VRM` or 1.0 `VRMC_vrm`).
struct VrmHumanoid {
  int version = 0;                        // 0 for VRM 0.x, 1 for VRM 1.0
  std::map<std::string, int> bones;       // VRM bone name -> glTF node index
};

struct Skeleton {
  std::string source;                     // the path it was loaded from
  size_t size_bytes = 0;                  // the file's size, buffers in separate files included
  std::vector<SkeletonNode> nodes;        // index == glTF node index
  std::vector<int> roots;                 // roots of the default scene (or of all scenes)
  std::vector<SkeletonSkin> skins;
  Bounds bounds;                          // mesh bounds in world space (rest pose)
  float height = 0.0f;                    // bounds height along +Y, metres as the file says
  std::optional<VrmHumanoid> vrm;
  std::vector<std::string> warnings;      // what loaded but looked off (missing images, ...)

  size_t joint_count() const;
  // Whether `ancestor` is `node` or lies on its path to the root.
  bool is_ancestor(int ancestor, int node) const;
  // Every node below `node`, depth first, `node` itself excluded.
  std::vector<int> descendants(int node) const;
  // Recomputes rest_world and depth from rest_local; roots first.
  void update_world();
};

}  // namespace embody
