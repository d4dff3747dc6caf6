// Loads a Skeleton from a .glb, .gltf (+ .bin) or .vrm file. Images are never decoded.
//
// Every file is treated as built by an attacker: the container and the JSON are checked by a
// pre-scan (gltf_prescan.hpp) before anything builds a DOM, every offset + length and count x
// stride is computed without overflow, the work after parsing has a budget, and no file is opened
// that the caller did not hand over (ExternalFiles) or that lies outside the .gltf's own folder.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <embody/avatar/skeleton.hpp>

namespace embody {

// Every load failure; what() is "<file>: <what is wrong>", e.g.
// "x.glb: accessors[7] runs past the end of bufferViews[2] (needs 4800 bytes, has 4096)".
class AvatarLoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What one load may cost. The defaults are safe for any caller (a few hundred MB and a second or
// two at worst) and far above any real avatar (the corpus' largest: 132 nodes, 3250 accessors,
// 245 skin joints, JSON 9 deep and 58,000 values). A count limit of 0 means no limit; the JSON
// depth is always bounded (0 takes the default), since what parses JSON after the pre-scan
// recurses.
struct LoadOptions {
  // The file, its external buffers (each time a buffer names one) and its decoded data: URIs.
  size_t max_bytes = 256u << 20;
  bool read_weights = true;    // scan skin weights to mark weighted joints
  // The JSON text before it is parsed (a GLB's JSON chunk).
  size_t max_json_depth = 64;          // glTF needs about 8, VRM extensions and extras a few more
  size_t max_json_bytes = 64u << 20;
  size_t max_json_values = 1000000;    // every value, object and array (a DOM takes 16-100 bytes each)
  size_t max_extension_values = 200000;  // values inside extras and extensions (tinygltf copies them)
  // Counts of what tinygltf builds, checked by the pre-scan before it runs (0: no limit).
  size_t max_nodes = 20000, max_accessors = 50000, max_meshes = 10000;
  size_t max_primitives = 20000;        // over all meshes
  size_t max_morph_targets = 20000;     // over all primitives
  size_t max_skins = 2000;
  size_t max_skin_joints = 65536;       // over all skins
  size_t max_buffer_views = 50000, max_buffers = 1024;
  size_t max_images = 4096, max_textures = 4096, max_samplers = 4096, max_materials = 4096;
  size_t max_animations = 4096;
  size_t max_animation_channels = 131072;  // channels and samplers over all animations
  size_t max_scenes = 256, max_cameras = 1024;
  // Accessor elements the loader reads after parsing (skin weights, mesh bounds without min/max,
  // inverse bind matrices), each read once however many nodes use it, plus 4 for each mesh
  // primitive each node that uses the mesh visits, twice (0: no limit). 8 million take about 0.2 s
  // (the corpus' largest reads under 400,000); 20 times that under ASan.
  size_t max_elements_read = 8000000;
};

// Files a .gltf names beside itself, read by the caller; the loader then opens no file at all.
struct ExternalFiles {
  std::map<std::string, std::vector<uint8_t>> buffers;  // uri as the file writes it -> bytes
  std::set<std::string> images;                         // image uris that exist (never read: images are not decoded)
};

// Throws AvatarLoadError; never crashes or hangs on damaged input. Reads the file, then what
// read_external_files allows, then loads it as load_skeleton_from_memory does.
Skeleton load_skeleton(const std::string& path, const LoadOptions& options = {});

// The same from bytes in memory; `name` is used in messages. The loader opens no file: a buffer
// or image uri is answered from `externals` only (an image listed there exists, one not listed
// is missing and a warning; a buffer not listed is refused as missing).
Skeleton load_skeleton_from_memory(std::span<const uint8_t> bytes, const std::string& name,
                                   const ExternalFiles& externals, const LoadOptions& options = {});

// The same, with external files read from `base_dir` by read_external_files' rules; an empty
// `base_dir` reads no file at all (an external buffer is refused as missing).
Skeleton load_skeleton_from_memory(std::span<const uint8_t> bytes, const std::string& name,
                                   const std::string& base_dir, const LoadOptions& options = {});

// For a .gltf (or .glb) on disk: its external buffers (relative uris only, resolved inside the
// file's own folder: no "..", no absolute path, no URL, no symlink leading outside; within
// options.max_bytes in total with the file itself) and which of its image uris exist. A uri that
// breaks a rule or names no regular file is left out (the load then says why). Pre-scans the JSON
// first (never recursive); throws AvatarLoadError when the file or the total is over a limit.
ExternalFiles read_external_files(const std::string& gltf_path, const LoadOptions& options);

}  // namespace embody
