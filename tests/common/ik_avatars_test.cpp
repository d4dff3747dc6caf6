// Every corpus humanoid driven by every corpus clip through the calibration a client would do
// (issue 17; `embody-avatar ik-table` prints the same figures): the avatar's eyes stay on the
// headset, no elbow or knee bends the wrong way, the arm stretch stays in its bounds, and every
// controller the stretched arm can reach is reached.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <embody/avatar/gltf_loader.hpp>
#include <embody/eval/bvh.hpp>
#include <embody/eval/ik_eval.hpp>
#include <embody/recognize/classifier.hpp>
#include "test_paths.hpp"

namespace embody {
namespace {

struct ClipSkeleton {
  std::string name;
  BvhClip clip;
  Skeleton skeleton;
  HumanoidMap map;
};

std::vector<ClipSkeleton> corpus_clips(const std::filesystem::path& dir) {
  std::vector<ClipSkeleton> out;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".bvh") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    BvhResult bvh = load_bvh(f.string());
    EXPECT_TRUE(bvh.clip) << bvh.error;
    if (!bvh.clip) continue;
    ClipSkeleton c{f.filename().string(), std::move(*bvh.clip), {}, {}};
    c.skeleton = c.clip.skeleton();
    c.map = classify(c.skeleton);
    EXPECT_TRUE(c.map.humanoid) << f << ": " << c.map.reason;
    if (c.map.humanoid) out.push_back(std::move(c));
  }
  return out;
}

TEST(IkAvatars, EveryCorpusHumanoidOnEveryClipThroughCalibration) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  const std::vector<ClipSkeleton> clips = corpus_clips(*corpus / "motions");
  ASSERT_FALSE(clips.empty());
  int pairs = 0, met = 0;
  for (const auto& file : test::avatar_files(*corpus / "avatars")) {
    Skeleton avatar = load_skeleton(file.string());
    HumanoidMap map = classify(avatar);
    if (!map.humanoid) continue;  // the corpus's quadrupeds and hands
    for (const ClipSkeleton& c : clips) {
      SCOPED_TRACE(file.string() + " on " + c.name);
      IkEvalOptions o;
      o.avatar = &avatar;
      o.avatar_map = &map;
      const IkEvalResult r = evaluate_ik(c.clip, c.skeleton, c.map, o);
      ASSERT_TRUE(r.ok) << r.error;
      ++pairs;
      met += meets_avatar_targets(r);
      EXPECT_TRUE(meets_avatar_targets(r)) << "hands within 1 cm on " << 100.0 * r.avatar_hand_within_1cm
                                           << "% of hand-frames (99% wanted)";
      std::printf("%-60.60s %-32s hands %5.2f cm, %5.1f%% within 1 cm, stretch %4.2f-%4.2f%s\n", file.string().c_str(),
                  c.name.c_str(), r.avatar_hand_cm, 100.0 * r.avatar_hand_within_1cm, r.avatar_stretch_min,
                  r.avatar_stretch_max, meets_avatar_targets(r) ? "" : "  MISSES");
      EXPECT_LE(r.avatar_head_max_cm, 1.0);
      EXPECT_EQ(r.avatar_limit_violations, 0u) << "worst wrong-way bend " << r.avatar_worst_bend_deg << " degrees";
      EXPECT_GE(r.avatar_stretch_min, kArmStretchMin);
      EXPECT_LE(r.avatar_stretch_max, kArmStretchMax);
      EXPECT_LE(r.avatar_hand_reachable_max_cm, 1.0) << "a controller within the stretched arm's reach was missed";
      EXPECT_GE(r.avatar_reachable_fraction, 0.99);
    }
  }
  std::printf("%d of %d avatar-clip pairs meet every target\n", met, pairs);
  EXPECT_GE(pairs, 100);
}

}  // namespace
}  // namespace embody
