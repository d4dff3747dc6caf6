// Fuzz target: the BVH motion capture reader (embody::parse_bvh), then the skeleton and poses it
// builds from what parses.
//
// Promises checked: a failure names a line; a clip that parses has parents before children,
// channels that fit the frame, frame_count x channel_count values, and a skeleton with one node
// per joint; local and world poses of its first and last frames come out sized per joint.
#include <cstdint>
#include <string_view>
#include <vector>

#include <embody/eval/bvh.hpp>
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace embody;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (float units : {kCmuBvhUnit, 0.01f}) {
    BvhResult r = parse_bvh(text, units);
    if (!r.clip) {
      FUZZ_CHECK(!r.error.empty());
      continue;
    }
    const BvhClip& clip = *r.clip;
    FUZZ_CHECK(!clip.joints.empty());
    size_t channels = 0;
    for (size_t i = 0; i < clip.joints.size(); ++i) {
      const BvhJoint& j = clip.joints[i];
      FUZZ_CHECK(j.parent >= -1 && j.parent < static_cast<int>(i));
      FUZZ_CHECK(j.first_channel + j.channels.size() <= clip.channel_count);
      channels += j.channels.size();
    }
    FUZZ_CHECK(channels == clip.channel_count);
    FUZZ_CHECK(clip.values.size() == clip.frame_count * clip.channel_count);
    Skeleton sk = clip.skeleton();
    FUZZ_CHECK(sk.nodes.size() == clip.joints.size());
    if (clip.frame_count > 0) {
      std::vector<Transform> local;
      std::vector<vec3> positions;
      std::vector<quat> rotations;
      for (size_t frame : {size_t(0), clip.frame_count - 1}) {
        clip.local_pose(frame, local);
        FUZZ_CHECK(local.size() == clip.joints.size());
        clip.world_pose(frame, positions, rotations);
        FUZZ_CHECK(positions.size() == clip.joints.size() && rotations.size() == clip.joints.size());
      }
    }
  }
  return 0;
}
