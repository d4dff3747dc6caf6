// Fuzz target: the glTF / GLB / VRM loader (embody::load_skeleton_from_memory) and, on whatever
// loads, the humanoid classifier (both strategies) and the IK rig built from its map - the path
// every avatar file takes at server start.
//
// Promises checked: the only exception is AvatarLoadError, with a message; a skeleton that loads
// has parents and children that index its own nodes and agree with each other, roots that are
// nodes, skins whose joints are nodes; a classification maps slots to existing nodes only, and
// says why when it is not a humanoid.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <span>

#include <embody/recognize/classifier.hpp>
#include <embody/eval/seed_classifier.hpp>
#include "fuzz_check.hpp"
#include <embody/avatar/gltf_loader.hpp>
#include <embody/ik/rig.hpp>

namespace {

using namespace embody;

void check_skeleton(const Skeleton& s) {
  const int n = static_cast<int>(s.nodes.size());
  for (int i = 0; i < n; ++i) {
    const auto& node = s.nodes[i];
    FUZZ_CHECK(node.parent >= -1 && node.parent < n);
    FUZZ_CHECK(node.parent != i);
    for (int c : node.children) {
      FUZZ_CHECK(c >= 0 && c < n);
      FUZZ_CHECK(s.nodes[c].parent == i);
    }
  }
  for (int r : s.roots) FUZZ_CHECK(r >= 0 && r < n);
  for (const auto& skin : s.skins) {
    for (int j : skin.joints) FUZZ_CHECK(j >= 0 && j < n);
    FUZZ_CHECK(skin.skeleton >= -1 && skin.skeleton < n);
  }
  if (s.vrm)
    for (const auto& [bone, node] : s.vrm->bones) FUZZ_CHECK(node >= 0 && node < n);
}

void check_map(const Skeleton& s, const HumanoidMap& m) {
  const int n = static_cast<int>(s.nodes.size());
  for (int node : m.nodes) FUZZ_CHECK(node >= -1 && node < n);
  if (!m.humanoid) FUZZ_CHECK(!m.reason.empty());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  LoadOptions options;  // an upload's (server/app/avatar_uploads.hpp), the defaults for the rest
  options.max_bytes = 20u << 20;  // the server's default max-avatar-bytes
  options.max_nodes = 5000, options.max_accessors = 20000, options.max_meshes = 2000;
  Skeleton skeleton;
  try {
    // No base folder: an external buffer URI is refused, the loader opens no file.
    skeleton = load_skeleton_from_memory(std::span<const uint8_t>(data, size), "fuzz.glb", "", options);
  } catch (const AvatarLoadError& e) {
    FUZZ_CHECK(std::strlen(e.what()) > 0);
    return 0;
  }
  check_skeleton(skeleton);
  for (Strategy strategy : {Strategy::seed, Strategy::full}) {
    const HumanoidMap map = classify(skeleton, strategy);
    check_map(skeleton, map);
    if (strategy == Strategy::full && map.humanoid) {
      IkRig rig(skeleton, map);
      if (!rig.valid()) FUZZ_CHECK(!rig.error().empty());
    }
  }
  return 0;
}
