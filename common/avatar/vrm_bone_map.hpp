// Reads the humanoid bone map of a VRM file (0.x `VRM` or 1.0 `VRMC_vrm` extension) as data.
#pragma once

#include <optional>
#include <string>

#include <embody/avatar/skeleton.hpp>

namespace tinygltf {
class Model;
}

namespace embody {

// nullopt when the file has no VRM humanoid; throws AvatarLoadError when a bone names a node that
// does not exist.
std::optional<VrmHumanoid> read_vrm_humanoid(const tinygltf::Model& model, int node_count, const std::string& file);

}  // namespace embody
