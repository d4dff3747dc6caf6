// BVH motion capture reader: HIERARCHY (joints, offsets, channels in any order) and MOTION
// (frames of channel values). Produces a Skeleton in the rest pose given by the OFFSETs and the
// per-frame local transforms, in metres via a units factor.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <embody/avatar/math.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

// CMU's BVH conversions use 1 unit = 1/0.45 inch.
inline constexpr float kCmuBvhUnit = 0.056444f;

enum class BvhChannel : uint8_t { x_position, y_position, z_position, x_rotation, y_rotation, z_rotation };

struct BvhJoint {
  std::string name;              // as in the file; End Sites get "<parent>_End"
  int parent = -1;               // joint index, -1 for the root
  vec3 offset{0.0f};             // metres
  std::vector<BvhChannel> channels;
  size_t first_channel = 0;      // index of its first value within a frame
  bool end_site = false;
  int line = 0;                  // where it is declared
};

struct BvhClip {
  std::vector<BvhJoint> joints;  // parents before children; index == Skeleton node index
  size_t channel_count = 0;
  size_t frame_count = 0;
  float frame_time = 1.0f / 120.0f;
  float units = kCmuBvhUnit;     // metres per file unit, applied to offsets and positions
  std::vector<float> values;     // frame_count x channel_count, positions already in metres

  // The rest pose (OFFSETs, no rotation) as a Skeleton: nodes named as in the file, roots[0] the
  // root joint, bounds from every joint and end site. End sites are nodes with is_joint = false.
  Skeleton skeleton() const;
  // Local transform of every joint at `frame` (translation = offset + position channels).
  // `out` is resized to joints.size(); frame must be < frame_count.
  void local_pose(size_t frame, std::vector<Transform>& out) const;
  // World position and rotation of every joint at `frame` (root placed at the file's origin).
  void world_pose(size_t frame, std::vector<vec3>& positions, std::vector<quat>& rotations) const;
  void world_positions(size_t frame, std::vector<vec3>& positions) const;
};

struct BvhResult {
  std::optional<BvhClip> clip;
  std::string error;             // "line N: what is wrong" when clip is empty
};

// Never throws and never crashes on damaged input: any problem comes back as an error naming
// the line. Accepts LF and CRLF line ends, tabs or spaces, any channel order.
BvhResult parse_bvh(std::string_view text, float units = kCmuBvhUnit);
BvhResult load_bvh(const std::string& path, float units = kCmuBvhUnit);

}  // namespace embody
