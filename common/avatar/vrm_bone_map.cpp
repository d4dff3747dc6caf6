#include <embody/avatar/vrm_bone_map.hpp>

#include <tiny_gltf.h>

#include <embody/avatar/gltf_loader.hpp>

namespace embody {
namespace {

// The bone's "node" as an index (a real truncated, as tinygltf's GetNumberAsInt does); -1 when it
// is missing, not a number or a real outside int (GetNumberAsInt would convert 1e300: undefined).
int node_index(const tinygltf::Value& v) {
  if (!v.IsObject() || !v.Has("node")) return -1;
  const auto& n = v.Get("node");
  if (n.IsInt()) return n.Get<int>();
  if (!n.IsReal()) return -1;
  const double d = n.Get<double>();
  return d > -2147483648.0 && d < 2147483648.0 ? static_cast<int>(d) : -1;
}

void add_bone(VrmHumanoid& h, const std::string& bone, int node, int node_count, const std::string& file) {
  if (node < 0 || node >= node_count) {
    // The bone's name is the file's: at most 64 bytes of it go into the message.
    const std::string shown = bone.size() <= 64 ? bone : bone.substr(0, 64) + "...";
    throw AvatarLoadError(file + ": VRM humanoid bone '" + shown + "' names nodes[" + std::to_string(node) +
                          "], which does not exist");
  }
  h.bones[bone] = node;
}

}  // namespace

std::optional<VrmHumanoid> read_vrm_humanoid(const tinygltf::Model& model, int node_count, const std::string& file) {
  auto vrm1 = model.extensions.find("VRMC_vrm");
  if (vrm1 != model.extensions.end() && vrm1->second.Has("humanoid")) {
    const auto& bones = vrm1->second.Get("humanoid").Get("humanBones");
    if (!bones.IsObject()) return std::nullopt;
    VrmHumanoid h;
    h.version = 1;
    for (const auto& key : bones.Keys()) add_bone(h, key, node_index(bones.Get(key)), node_count, file);
    return h;
  }
  auto vrm0 = model.extensions.find("VRM");
  if (vrm0 != model.extensions.end() && vrm0->second.Has("humanoid")) {
    const auto& bones = vrm0->second.Get("humanoid").Get("humanBones");
    if (!bones.IsArray()) return std::nullopt;
    VrmHumanoid h;
    h.version = 0;
    for (size_t i = 0; i < bones.ArrayLen(); ++i) {
      const auto& b = bones.Get(static_cast<int>(i));
      if (!b.IsObject() || !b.Has("bone") || !b.Get("bone").IsString()) continue;
      add_bone(h, b.Get("bone").Get<std::string>(), node_index(b), node_count, file);
    }
    return h;
  }
  return std::nullopt;
}

}  // namespace embody
