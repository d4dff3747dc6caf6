// The checks a file passes before anything builds a model from it: the GLB container (every
// chunk inside the file, what tinygltf 2.7 does not fully check) and one pass over the JSON text
// with a SAX handler (nlohmann's SAX parser is iterative: no recursion, no DOM), which refuses
// what would make tinygltf, nlohmann's DOM or the loader recurse, allocate or loop without bound.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <embody/avatar/gltf_loader.hpp>

namespace embody {

// The parts of a file that tinygltf reads: the JSON text and, for a GLB, the BIN chunk's payload
// (empty when there is none).
struct GltfParts {
  bool binary = false;
  std::string_view json;
  std::span<const uint8_t> bin;
};

// Splits a .glb/.vrm (GLB magic) or a .gltf (a JSON object). For a GLB: the header's length
// within the file, the JSON chunk first and inside the length, a second chunk with its 8-byte
// header inside the length (tinygltf 2.7 forgets the header and reads 8 bytes past the end).
// Throws AvatarLoadError "<name>: ..." naming what is wrong.
GltfParts split_gltf_file(std::span<const uint8_t> bytes, const std::string& name);

// A buffer's or an image's uri that names a file (not a data: URI), as the file writes it.
struct GltfFileUri {
  size_t index = 0;  // buffers[index] or images[index]
  std::string uri;
};

// What the pre-scan counted, and what the load needs to know before tinygltf runs.
struct GltfOutline {
  size_t depth = 0;   // deepest nesting (the root object is 1)
  size_t values = 0;  // every value, object and array
  size_t extension_values = 0;
  size_t nodes = 0, accessors = 0, meshes = 0, primitives = 0, morph_targets = 0, skins = 0,
         skin_joints = 0, buffer_views = 0, buffers = 0, images = 0, textures = 0, samplers = 0,
         materials = 0, animations = 0, animation_channels = 0, scenes = 0, cameras = 0;
  std::vector<GltfFileUri> buffer_files;  // buffers that name a file
  std::vector<GltfFileUri> image_files;   // images that name a file (uris over 4 KB are left out)
  // Bytes tinygltf makes beside the file's own: decoded data: URIs (buffers and images) and, in
  // a GLB, each further buffer without a uri (tinygltf copies the BIN chunk into every one).
  uint64_t embedded_bytes = 0;
};

// One pass over `parts.json` (iterative). Refuses, naming the place: JSON over max_json_bytes,
// nested deeper than max_json_depth, over max_json_values or max_extension_values; more nodes,
// accessors, meshes, primitives, ... than the options allow; a count, byteOffset, byteLength or
// byteStride that is negative, not an integer, over 2^53 or (a count) more than the file's
// buffers could hold; an index tinygltf would truncate to 32 bits; two members of the root
// object with the same array name. Throws AvatarLoadError "<name>: ...".
GltfOutline prescan_gltf_json(const GltfParts& parts, const std::string& name,
                              const LoadOptions& options);

}  // namespace embody
