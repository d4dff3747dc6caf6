// Loads a Skeleton from a .glb, .gltf (+ .bin) or .vrm file. Images are never decoded.
#pragma once

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>

#include <embody/avatar/skeleton.hpp>

namespace embody {

// Every load failure; what() is "<file>: <what is wrong>", e.g.
// "x.glb: accessors[7] runs past the end of bufferViews[2] (needs 4800 bytes, has 4096)".
class AvatarLoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct LoadOptions {
  size_t max_bytes = 0;        // refuse files larger than this (0: no limit)
  bool read_weights = true;    // scan skin weights to mark weighted joints
  // Refuse models with more than these (0: no limit): an untrusted upload's bound on the work
  // after parsing.
  size_t max_nodes = 0, max_accessors = 0, max_meshes = 0;
};

// Throws AvatarLoadError; never crashes or hangs on damaged input.
Skeleton load_skeleton(const std::string& path, const LoadOptions& options = {});

// The same from bytes in memory; `name` is used in messages, `base_dir` resolves external URIs
// (empty: external buffers are refused as missing).
Skeleton load_skeleton_from_memory(std::span<const uint8_t> bytes, const std::string& name,
                                   const std::string& base_dir, const LoadOptions& options = {});

}  // namespace embody
