#include "ik_eval.hpp"

#include <gtest/gtest.h>

#include "bvh.hpp"
#include "classifier.hpp"
#include "test_paths.hpp"

namespace embody {
namespace {

// The targets for the full solver on a corpus clip, measured as `embody-avatar ik-eval`
// measures them (the clip's own skeleton, recognised by the classifier).
void check_clip_targets(const std::string& file) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  BvhResult bvh = load_bvh((*corpus / "motions" / file).string());
  ASSERT_TRUE(bvh.clip) << bvh.error;
  Skeleton sk = bvh.clip->skeleton();
  HumanoidMap map = classify(sk, Strategy::full);
  ASSERT_TRUE(map.humanoid) << map.reason;
  IkEvalOptions full, base;
  base.solver = Solver::baseline;
  IkEvalResult f = evaluate_ik(*bvh.clip, sk, map, full);
  IkEvalResult b = evaluate_ik(*bvh.clip, sk, map, base);
  ASSERT_TRUE(f.ok && b.ok) << f.error << b.error;
  EXPECT_LE(f.mpjpe_cm, 8.0);
  EXPECT_LE(f.upper_cm, 4.0);
  EXPECT_LE(f.hands_reachable_cm, 1.0);
  EXPECT_LE(f.hands_reachable_max_cm, 1.0);
  EXPECT_GT(f.reachable_fraction, 0.5);
  EXPECT_LE(f.jitter_ratio, 2.0);
  EXPECT_LE(f.mpjpe_cm, 0.5 * b.mpjpe_cm) << "baseline " << b.mpjpe_cm;
}

TEST(IkEval, WaveHelloMeetsTheTargets) { check_clip_targets("cmu_141_16_wave_hello.bvh"); }

}  // namespace
}  // namespace embody
