// The classifier on variants of every corpus humanoid made at run time (skeleton_variants.hpp):
// the same labels must hold, and the sides must stay anatomical in every one of them.
#include <embody/recognize/classifier.hpp>
#include <embody/eval/seed_classifier.hpp>

#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <string>

#include <embody/recognize/bone_lexicon.hpp>
#include "classifier_corpus.hpp"
#include "skeleton_variants.hpp"

namespace embody {
namespace {

struct VariantRun {
  test::Score score;
  std::map<std::string, HumanoidMap> results;
};

// Scores a variant of every corpus avatar against the corpus labels.
VariantRun run_variant(const std::string& what, Strategy strategy, const std::function<Skeleton(const Skeleton&)>& make) {
  VariantRun run;
  const auto labels = test::load_labels(*test::corpus_dir() / "labels");
  for (const auto& a : test::corpus_avatars()) run.results[a.stem] = classify(make(a.skeleton), strategy);
  run.score = test::score(labels, run.results);
  test::print_score(what + (strategy == Strategy::seed ? " seed" : " full"), run.score);
  return run;
}

void expect_like_corpus(const VariantRun& run) {
  EXPECT_EQ(run.score.rigs_ok, run.score.rigs);
  EXPECT_EQ(run.score.swaps, 0);
  EXPECT_EQ(run.score.verdict_wrong, 0);
  EXPECT_GE(run.score.all_pct(), 99.0);
}

class ClassifierVariants : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!test::corpus_dir()) GTEST_SKIP() << test::corpus_missing_message();
  }
};

TEST_F(ClassifierVariants, NamesThatSayNothing) {
  auto make = [](const Skeleton& s) { return test::with_meaningless_names(s); };
  run_variant("Bone.###", Strategy::seed, make);
  VariantRun run = run_variant("Bone.###", Strategy::full, make);
  EXPECT_GE(run.score.rig_pct(), 90.0) << "rigs fully right from structure and geometry alone";
  EXPECT_EQ(run.score.swaps, 0) << "sides come from geometry, not names";
  for (const auto& [stem, m] : run.results) EXPECT_FALSE(m.names_mirrored) << stem;
}

TEST_F(ClassifierVariants, MirroredNamesKeepAnatomicalSides) {
  auto make = [](const Skeleton& s) { return test::with_mirrored_names(s); };
  run_variant("mirrored names", Strategy::seed, make);
  VariantRun run = run_variant("mirrored names", Strategy::full, make);
  expect_like_corpus(run);
  // Every humanoid whose names state sides must be reported as mirrored.
  for (const auto& lab : test::load_labels(*test::corpus_dir() / "labels")) {
    if (!lab.humanoid) continue;
    const auto& a = *std::find_if(test::corpus_avatars().begin(), test::corpus_avatars().end(),
                                  [&](const test::CorpusAvatar& c) { return c.stem == lab.stem; });
    int arm = lab.node_index.at("leftUpperArm");
    bool named = analyze_bone_name(a.skeleton.nodes[arm].name).side != NameSide::none || a.skeleton.vrm.has_value();
    if (named) {
      EXPECT_TRUE(run.results[lab.stem].names_mirrored) << lab.stem;
    }
  }
}

TEST_F(ClassifierVariants, TurnedAboutUp) {
  for (float degrees : {90.0f, 180.0f}) {
    auto make = [degrees](const Skeleton& s) { return test::turned(s, degrees); };
    std::string what = "turned " + std::to_string(int(degrees));
    run_variant(what, Strategy::seed, make);
    VariantRun run = run_variant(what, Strategy::full, make);
    expect_like_corpus(run);
  }
}

TEST_F(ClassifierVariants, ScaledBy100) {
  auto make = [](const Skeleton& s) { return test::scaled(s, 100.0f); };
  run_variant("scaled 100", Strategy::seed, make);
  expect_like_corpus(run_variant("scaled 100", Strategy::full, make));
}

TEST_F(ClassifierVariants, WrappedInExtraTransforms) {
  auto make = [](const Skeleton& s) { return test::with_extra_wrappers(s); };
  run_variant("wrapped", Strategy::seed, make);
  expect_like_corpus(run_variant("wrapped", Strategy::full, make));
}

// Beyond the brief: two changes at once, and a file that ignores glTF's +Y up (lying on its
// back along +Z, no wrapper). The sides must still be anatomical.
TEST_F(ClassifierVariants, NamelessAndTurned) {
  auto make = [](const Skeleton& s) { return test::turned(test::with_meaningless_names(s), 90.0f); };
  VariantRun run = run_variant("Bone.### turned 90", Strategy::full, make);
  EXPECT_GE(run.score.rig_pct(), 90.0);
  EXPECT_EQ(run.score.swaps, 0);
}

TEST_F(ClassifierVariants, ZUpWithoutWrapper) {
  auto make = [](const Skeleton& s) { return test::wrapped(s, {test::rotation_about({1, 0, 0}, 90.0f)}); };
  VariantRun run = run_variant("Z up", Strategy::full, make);
  EXPECT_GE(run.score.rig_pct(), 90.0);
  EXPECT_EQ(run.score.swaps, 0);
  for (const auto& [stem, m] : run.results)
    if (m.humanoid) {
      EXPECT_NEAR(m.up.z, 1.0f, 1e-3f) << stem;
    }
  VariantRun nameless = run_variant("Bone.### Z up", Strategy::full, [](const Skeleton& s) {
    return test::wrapped(test::with_meaningless_names(s), {test::rotation_about({1, 0, 0}, 90.0f)});
  });
  EXPECT_GE(nameless.score.rig_pct(), 90.0);
  EXPECT_EQ(nameless.score.swaps, 0);
}

TEST(SkeletonVariants, SideWordSwap) {
  EXPECT_EQ(test::swap_side_words("mixamorig:LeftUpLeg"), "mixamorig:RightUpLeg");
  EXPECT_EQ(test::swap_side_words("Bip001 L Thigh_00"), "Bip001 R Thigh_00");
  EXPECT_EQ(test::swap_side_words("hand.l"), "hand.r");
  EXPECT_EQ(test::swap_side_words("LHipJoint"), "RHipJoint");
  EXPECT_EQ(test::swap_side_words("calf_l"), "calf_r");
  EXPECT_EQ(test::swap_side_words("\xe5\xb7\xa6\xe8\x85\x95"), "\xe5\x8f\xb3\xe8\x85\x95");
  EXPECT_EQ(test::swap_side_words("Spine1"), "Spine1");
}

}  // namespace
}  // namespace embody
