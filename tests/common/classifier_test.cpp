// The classifier on real avatars: the shared corpus against its hand-made labels (both
// strategies printed, `full` held to its targets), the project's own avatars, CMU BVH skeletons,
// and the refusals.
#include <embody/recognize/classifier.hpp>
#include <embody/eval/seed_classifier.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include <embody/eval/bvh.hpp>
#include "classification_score.hpp"
#include "classifier_corpus.hpp"
#include <embody/avatar/gltf_loader.hpp>
#include "test_paths.hpp"

namespace embody {
namespace {

namespace fs = std::filesystem;

TEST(ClassifierCorpus, FullMeetsTargetsSeedIsTheBaseline) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  const auto& avatars = test::corpus_avatars();
  const auto labels = test::load_labels(*corpus / "labels");
  ASSERT_EQ(avatars.size(), labels.size());

  for (Strategy strategy : {Strategy::seed, Strategy::full}) {
    std::map<std::string, HumanoidMap> results;
    for (const auto& a : avatars) results[a.stem] = classify(a.skeleton, strategy);
    test::Score s = test::score(labels, results);
    test::print_score(strategy == Strategy::seed ? "corpus seed" : "corpus full", s);
    if (strategy == Strategy::seed) continue;

    EXPECT_EQ(s.rigs_ok, s.rigs) << "every humanoid needs all its required slots right";
    EXPECT_GE(s.all_pct(), 99.0) << "scored slots right (body and fingers)";
    EXPECT_GE(s.body_pct(), 99.0);
    EXPECT_EQ(s.swaps, 0);
    EXPECT_EQ(s.verdict_wrong, 0);
    EXPECT_EQ(s.missing, 0);
    for (const auto& lab : labels) {
      const HumanoidMap& m = results[lab.stem];
      if (!lab.humanoid) {
        EXPECT_FALSE(m.humanoid) << lab.stem;
        EXPECT_FALSE(m.reason.empty()) << lab.stem << ": a refusal names what is missing";
      } else {
        EXPECT_EQ(m.names_mirrored, lab.names_mirrored) << lab.stem;
        EXPECT_TRUE(m.pose == "T" || m.pose == "A" || m.pose == "other") << lab.stem;
        EXPECT_NEAR(glm::dot(m.up, vec3(0, 1, 0)), 1.0f, 1e-3f) << lab.stem << ": every corpus rig is +Y up";
      }
    }
  }
}

// The scorer itself, on the tool's JSON, agrees with the C++ score (when python3 and the tool
// are there; the assertions above stand without them).
TEST(ClassifierCorpus, ScorerOnToolOutputAgrees) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  const fs::path tool = test::binary_dir() / "bin" / "embody-avatar";
  const fs::path scorer = corpus->parent_path() / "tools" / "score_classification.py";
  if (!fs::exists(tool) || !fs::exists(scorer) || std::system("python3 --version > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "needs " << tool << ", " << scorer << " and python3";
  const fs::path out = fs::temp_directory_path() / ("classify_" + std::to_string(::getpid()) + ".json");
  std::string files;
  for (const auto& a : test::corpus_avatars()) files += " '" + a.path.string() + "'";
  ASSERT_EQ(std::system(("'" + tool.string() + "' classify --json" + files + " > '" + out.string() + "'").c_str()), 0);
  const fs::path summary = out.string() + ".txt";
  std::system(("python3 '" + scorer.string() + "' '" + (*corpus / "labels").string() + "' '" + out.string() +
               "' | tail -n 1 > '" + summary.string() + "'")
                  .c_str());
  std::ifstream in(summary);
  std::string line;
  std::getline(in, line);

  std::map<std::string, HumanoidMap> results;
  for (const auto& a : test::corpus_avatars()) results[a.stem] = classify(a.skeleton, Strategy::full);
  EXPECT_EQ(line, test::score(test::load_labels(*corpus / "labels"), results).summary());
  fs::remove(out);
  fs::remove(summary);
}

// Our own generated avatars, labelled in the same format (tests/data/avatar_labels/).
TEST(ClassifierOwnAvatars, LabelledAvatarsAreFullyRight) {
  const fs::path labels_dir = test::source_dir() / "tests" / "data" / "avatar_labels";
  if (!fs::is_directory(labels_dir)) GTEST_SKIP() << "no tests/data/avatar_labels";
  const auto labels = test::load_labels(labels_dir);
  for (Strategy strategy : {Strategy::seed, Strategy::full}) {
    std::map<std::string, HumanoidMap> results;
    for (const auto& lab : labels) {
      const fs::path file = test::source_dir() / "assets" / "avatars" / lab.file;
      if (!fs::exists(file)) continue;
      results[lab.stem] = classify(load_skeleton(file.string()), strategy);
    }
    test::Score s = test::score(labels, results);
    test::print_score(strategy == Strategy::seed ? "own seed" : "own full", s);
    if (strategy == Strategy::full) {
      EXPECT_EQ(s.rigs_ok, s.rigs);
      EXPECT_EQ(s.swaps, 0);
      EXPECT_EQ(s.verdict_wrong, 0);
      EXPECT_GE(s.all_pct(), 99.0);
    }
  }
}

std::string detail_missing(const HumanoidMap& m) {
  std::string out;
  for (size_t i = 0; i < kSlotCount; ++i)
    if (is_required(slot_at(i)) && !m.has(slot_at(i))) out += std::string(slot_name(slot_at(i))) + " ";
  return out;
}

std::string name_of(const Skeleton& sk, const HumanoidMap& m, Slot s) {
  return m.has(s) ? sk.nodes[m.node(s)].name : "-";
}

// The CMU motion capture skeleton (what the IK engineer replays): every body slot by its name.
TEST(ClassifierBvh, CmuSkeletonNames) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  for (const auto& e : fs::directory_iterator(*corpus / "motions")) {
    if (e.path().extension() != ".bvh") continue;
    BvhResult r = load_bvh(e.path().string());
    ASSERT_TRUE(r.clip) << r.error;
    Skeleton sk = r.clip->skeleton();
    HumanoidMap m = classify(sk);
    ASSERT_TRUE(m.humanoid) << e.path() << ": " << m.reason;
    const std::map<Slot, std::string> want = {
        {Slot::hips, "Hips"},          {Slot::spine, "LowerBack"},          {Slot::chest, "Spine1"},
        {Slot::neck, "Neck"},          {Slot::head, "Head"},                {Slot::leftShoulder, "LeftShoulder"},
        {Slot::leftUpperArm, "LeftArm"}, {Slot::leftLowerArm, "LeftForeArm"}, {Slot::leftHand, "LeftHand"},
        {Slot::rightShoulder, "RightShoulder"}, {Slot::rightUpperArm, "RightArm"},
        {Slot::rightLowerArm, "RightForeArm"}, {Slot::rightHand, "RightHand"},
        {Slot::leftUpperLeg, "LeftUpLeg"}, {Slot::leftLowerLeg, "LeftLeg"},   {Slot::leftFoot, "LeftFoot"},
        {Slot::leftToes, "LeftToeBase"}, {Slot::rightUpperLeg, "RightUpLeg"}, {Slot::rightLowerLeg, "RightLeg"},
        {Slot::rightFoot, "RightFoot"}, {Slot::rightToes, "RightToeBase"},  {Slot::leftThumb, "LThumb"},
        {Slot::leftIndex, "LeftHandIndex1"}, {Slot::rightThumb, "RThumb"},  {Slot::rightIndex, "RightHandIndex1"}};
    for (const auto& [slot, name] : want) EXPECT_EQ(name_of(sk, m, slot), name) << e.path() << " " << slot_name(slot);
    EXPECT_FALSE(m.names_mirrored);
    EXPECT_NEAR(m.forward.z, 1.0f, 1e-3f);
  }
}

TEST(ClassifierRefuses, NonHumanoidsWithAReason) {
  Skeleton empty;
  HumanoidMap m = classify(empty);
  EXPECT_FALSE(m.humanoid);
  EXPECT_FALSE(m.reason.empty());

  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  for (const char* f : {"khr_fox_negative_bevy.glb", "q_fox_negative.glb", "hand_greenman_raylib.glb"}) {
    HumanoidMap r = classify(load_skeleton((*corpus / "avatars" / f).string()));
    EXPECT_FALSE(r.humanoid) << f;
    EXPECT_FALSE(r.reason.empty()) << f;
    EXPECT_TRUE(r.body_slots().empty()) << f << ": a refusal carries no slots";
    std::printf("  %s: %s\n", f, r.reason.c_str());
  }
}

// Scrambled rigs (names shuffled between bones, bones moved at random) never throw or crash,
// and whatever comes back is either a refusal with a reason or a complete body.
TEST(ClassifierRefuses, ScrambledRigsNeverThrow) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  std::mt19937 rng(1234);
  for (const auto& a : test::corpus_avatars()) {
    for (int round = 0; round < 4; ++round) {
      Skeleton sk = a.skeleton;
      std::vector<std::string> names;
      for (const auto& n : sk.nodes) names.push_back(n.name);
      std::shuffle(names.begin(), names.end(), rng);
      std::uniform_real_distribution<float> jitter(-0.5f, 0.5f);
      for (size_t i = 0; i < sk.nodes.size(); ++i) {
        sk.nodes[i].name = names[i];
        if (round >= 2) {
          sk.nodes[i].rest.translation += vec3(jitter(rng), jitter(rng), jitter(rng));
          sk.nodes[i].rest_local = sk.nodes[i].rest.matrix();
        }
      }
      sk.update_world();
      for (Strategy st : {Strategy::seed, Strategy::full}) {
        HumanoidMap m;
        EXPECT_NO_THROW(m = classify(sk, st)) << a.stem;
        if (m.humanoid) EXPECT_EQ(detail_missing(m), "") << a.stem;
        else EXPECT_FALSE(m.reason.empty()) << a.stem;
      }
    }
  }
}

TEST(ClassifierReport, PoseSizeAndStrategy) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  for (const auto& a : test::corpus_avatars()) {
    HumanoidMap m = classify(a.skeleton);
    EXPECT_EQ(m.strategy, "full");
    EXPECT_EQ(m.size_bytes, a.skeleton.size_bytes);
    bool big = a.skeleton.size_bytes > 10u * 1024u * 1024u;
    bool size_warning = false, pose_warning = false;
    for (const auto& w : m.warnings) {
      size_warning = size_warning || w.find("MB") != std::string::npos;
      pose_warning = pose_warning || w.find("pose") != std::string::npos;
    }
    EXPECT_EQ(size_warning, big) << a.stem;
    EXPECT_EQ(pose_warning, m.humanoid && m.pose == "other") << a.stem;
    EXPECT_EQ(classify(a.skeleton, Strategy::seed).strategy, "seed");
  }
}

}  // namespace
}  // namespace embody
