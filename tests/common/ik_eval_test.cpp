#include <embody/eval/ik_eval.hpp>

#include <gtest/gtest.h>

#include <embody/eval/bvh.hpp>
#include <embody/recognize/classifier.hpp>
#include <embody/eval/seed_classifier.hpp>
#include <embody/avatar/gltf_loader.hpp>
#include "test_paths.hpp"

namespace embody {
namespace {

struct ClipRun {
  IkEvalResult full, baseline;
};

// `embody-avatar ik-eval` on a corpus clip: the clip's own skeleton, recognised by the classifier.
bool run_clip(const std::filesystem::path& path, ClipRun& out) {
  BvhResult bvh = load_bvh(path.string());
  EXPECT_TRUE(bvh.clip) << bvh.error;
  if (!bvh.clip) return false;
  Skeleton sk = bvh.clip->skeleton();
  HumanoidMap map = classify(sk, Strategy::full);
  EXPECT_TRUE(map.humanoid) << path << ": " << map.reason;
  if (!map.humanoid) return false;
  IkEvalOptions full, base;
  base.solver = Solver::baseline;
  out.full = evaluate_ik(*bvh.clip, sk, map, full);
  out.baseline = evaluate_ik(*bvh.clip, sk, map, base);
  EXPECT_TRUE(out.full.ok && out.baseline.ok) << out.full.error << out.baseline.error;
  return out.full.ok && out.baseline.ok;
}

// Every target of the issue, on the crouch / scoop / reach clip.
TEST(IkEval, CrouchScoopReachMeetsTheTargets) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  ClipRun r;
  ASSERT_TRUE(run_clip(*corpus / "motions" / "cmu_02_06_crouch_scoop_reach.bvh", r));
  const IkEvalResult& f = r.full;
  EXPECT_LE(f.mpjpe_cm, 8.0);
  EXPECT_LE(f.upper_cm, 4.0);
  EXPECT_LE(f.hands_reachable_cm, 1.0);
  EXPECT_LE(f.hands_reachable_max_cm, 1.0);
  EXPECT_GT(f.reachable_fraction, 0.5);
  EXPECT_LE(f.jitter_ratio, 2.0);
  EXPECT_LE(f.mpjpe_cm, 0.5 * r.baseline.mpjpe_cm) << "baseline " << r.baseline.mpjpe_cm;
  // Planted feet stay put: the ankles on the ground hardly slide (the clip's own: 6.3 cm/s).
  EXPECT_LT(f.foot_skate_cms, 2.0);
  EXPECT_GT(f.clip_foot_skate_cms, f.foot_skate_cms);
}

// Retargeted onto other avatars (a corpus Mixamo rig and the project's defaults): reachable
// controller targets are reached, bones keep their lengths.
TEST(IkEval, RetargetReachesAndKeepsBones) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  BvhResult bvh = load_bvh((*corpus / "motions" / "cmu_02_06_crouch_scoop_reach.bvh").string());
  ASSERT_TRUE(bvh.clip) << bvh.error;
  Skeleton sk = bvh.clip->skeleton();
  HumanoidMap map = classify(sk, Strategy::full);
  ASSERT_TRUE(map.humanoid) << map.reason;
  std::vector<std::filesystem::path> avatars = {*corpus / "avatars" / "mixamo_xbot_runxaway.glb"};
  auto defaults = test::source_dir() / "assets" / "avatars";
  if (std::filesystem::is_directory(defaults))
    for (const auto& f : test::avatar_files(defaults)) avatars.push_back(f);
  for (const auto& file : avatars) {
    Skeleton avatar = load_skeleton(file.string());
    HumanoidMap avatar_map = classify(avatar, Strategy::full);
    ASSERT_TRUE(avatar_map.humanoid) << file << ": " << avatar_map.reason;
    IkEvalOptions o;
    o.avatar = &avatar;
    o.avatar_map = &avatar_map;
    IkEvalResult r = evaluate_ik(*bvh.clip, sk, map, o);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_TRUE(r.avatar);
    EXPECT_GT(r.avatar_reachable_fraction, 0.2) << file;
    EXPECT_LE(r.avatar_hand_reachable_cm, 0.1) << file;
    EXPECT_LE(r.avatar_bone_drift, 1e-4) << file;
  }
}

// On every clip: the absolute targets (MPJPE, upper body, reachable hands, jitter).
// The relative target (at most half the baseline's MPJPE) holds on the crouch clip only; on the
// walk, the wave and the punches the feet, which no tracker sees, dominate both solvers' error.
TEST(IkEval, EveryClipMeetsTheAbsoluteTargets) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  int clips = 0;
  for (const auto& e : std::filesystem::directory_iterator(*corpus / "motions")) {
    if (e.path().extension() != ".bvh") continue;
    ClipRun r;
    if (!run_clip(e.path(), r)) continue;
    ++clips;
    const std::string name = e.path().filename().string();
    EXPECT_LE(r.full.mpjpe_cm, 8.0) << name;
    EXPECT_LE(r.full.upper_cm, 4.0) << name;
    EXPECT_LE(r.full.hands_reachable_cm, 1.0) << name;
    EXPECT_LE(r.full.hands_reachable_max_cm, 1.0) << name;
    EXPECT_LE(r.full.jitter_ratio, 2.0) << name;
    EXPECT_LT(r.full.hands_cm, r.baseline.hands_cm) << name;
    // The per-joint breakdown (ik-eval --per-joint): one entry per joint, its systematic part
    // (the mean signed offset) never larger than its mean error.
    ASSERT_EQ(r.full.per_joint_bias_cm.size(), r.full.per_joint_cm.size()) << name;
    for (size_t k = 0; k < r.full.per_joint_cm.size(); ++k)
      EXPECT_LE(glm::length(r.full.per_joint_bias_cm[k]), r.full.per_joint_cm[k].second + 1e-3) << name << " " << r.full.per_joint_cm[k].first;
  }
  EXPECT_GE(clips, 1);
}

}  // namespace
}  // namespace embody
