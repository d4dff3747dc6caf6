// The anatomical sides from agreeing cues (body_geometry.cpp's facing votes): rigs built in memory
// whose only facing cue is one of the knees (at the real knee of a three-segment leg), the
// elbows, the thumbs, and rigs whose cues disagree. Every rig is classified with its names erased
// (test::with_meaningless_names), facing +Z and turned to face -Z.
#include <embody/recognize/classifier.hpp>
#include <embody/recognize/explain.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "classifier_corpus.hpp"
#include "skeleton_variants.hpp"
#include "synthetic_rig.hpp"

namespace embody {
namespace {

using test::Bone;
using test::name_at;

// What a rig has beyond a spine, a head and two arms and legs (facing +Z, left at +X).
struct RigShape {
  bool digitigrade = false;  // thigh, shin, a backward-bending hock, a foot at the ground
  float knee_bend = 0.0f;    // metres the knee sits in front of the hip-ankle line (plain legs)
  float toes = 0.0f;         // toes this far in front of the ankle (0: no toes)
  float face = 0.0f;         // an eye bone this far in front of the head (0: no face bones)
  float elbow_back = 0.0f;   // metres the elbow sits behind the shoulder-hand line
  float thumb = 0.0f;        // the thumb this far in front of the other fingers (0: no fingers)
};

void add_leg(std::vector<Bone>& v, float s, const std::string& side, const RigShape& r) {
  const std::string p = side + "_";
  v.push_back({p + "thigh", "hips", {s * 0.1f, 0.95f, 0.0f}});
  std::string last;
  if (r.digitigrade) {
    // A mech or animal leg: the knee forward, the hock far behind, the foot under the hip.
    v.push_back({p + "shin", p + "thigh", {s * 0.1f, 0.6f, 0.12f}});
    v.push_back({p + "hock", p + "shin", {s * 0.1f, 0.3f, -0.12f}});
    v.push_back({p + "foot", p + "hock", {s * 0.1f, 0.02f, -0.02f}});
  } else {
    v.push_back({p + "shin", p + "thigh", {s * 0.1f, 0.52f, r.knee_bend}});
    v.push_back({p + "foot", p + "shin", {s * 0.1f, 0.08f, 0.0f}});
  }
  if (r.toes != 0.0f) v.push_back({p + "toes", p + "foot", {s * 0.1f, 0.01f, r.toes}});
}

void add_arm(std::vector<Bone>& v, float s, const std::string& side, const RigShape& r) {
  const std::string p = side + "_";
  v.push_back({p + "collar", "chest", {s * 0.04f, 1.42f, 0.0f}});
  v.push_back({p + "upper", p + "collar", {s * 0.16f, 1.42f, 0.0f}});
  v.push_back({p + "lower", p + "upper", {s * 0.42f, 1.42f, -r.elbow_back}});
  v.push_back({p + "hand", p + "lower", {s * 0.66f, 1.42f, 0.0f}});
  if (r.thumb == 0.0f) return;
  const float z[] = {r.thumb, 0.02f, 0.0f, -0.02f, -0.04f};
  for (int f = 0; f < 5; ++f) {
    const float x = f == 0 ? 0.69f : 0.74f;
    const std::string n = p + "finger" + std::to_string(f);
    v.push_back({n, p + "hand", {s * x, f == 0 ? 1.41f : 1.42f, z[f]}});
    v.push_back({n + "_2", n, {s * (x + 0.03f), f == 0 ? 1.40f : 1.42f, z[f]}});
  }
}

Skeleton biped(const RigShape& r) {
  std::vector<Bone> v = {{"hips", "", {0.0f, 1.0f, 0.0f}},        {"spine", "hips", {0.0f, 1.12f, 0.0f}},
                         {"chest", "spine", {0.0f, 1.3f, 0.0f}},   {"neck", "chest", {0.0f, 1.48f, 0.0f}},
                         {"head", "neck", {0.0f, 1.58f, 0.0f}},    {"head_top", "head", {0.0f, 1.75f, 0.0f}}};
  if (r.face != 0.0f) v.push_back({"eye", "head", {0.0f, 1.64f, r.face}});
  add_leg(v, 1.0f, "l", r);
  add_leg(v, -1.0f, "r", r);
  add_arm(v, 1.0f, "l", r);
  add_arm(v, -1.0f, "r", r);
  return test::build(v);
}

// The face bone is named so (a face bone by name); every other name says nothing.
Skeleton nameless(const Skeleton& named) {
  Skeleton sk = test::with_meaningless_names(named);
  for (size_t i = 0; i < sk.nodes.size(); ++i)
    if (named.nodes[i].name == "eye") sk.nodes[i].name = "eye";
  return sk;
}

// Every limb slot holds the bone of the anatomical side (the rig's "l_" bones are its left).
void expect_sides(const Skeleton& named, const HumanoidMap& m, const std::string& what) {
  ASSERT_TRUE(m.humanoid) << what << ": " << m.reason;
  for (auto [slot, bone] : {std::pair{Slot::leftUpperArm, "upper"}, std::pair{Slot::leftHand, "hand"},
                            std::pair{Slot::leftUpperLeg, "thigh"}, std::pair{Slot::leftFoot, "foot"}}) {
    EXPECT_EQ(name_at(named, m, slot).rfind("l_", 0), 0u) << what << ": " << slot_name(slot) << " is "
                                                           << name_at(named, m, slot);
    EXPECT_EQ(name_at(named, m, mirror(slot)).rfind("r_", 0), 0u) << what << ": " << slot_name(mirror(slot))
                                                                   << " is " << name_at(named, m, mirror(slot));
  }
}

bool warns(const HumanoidMap& m, const std::string& words) {
  for (const auto& w : m.warnings)
    if (w.find(words) != std::string::npos) return true;
  return false;
}

void expect_sides_both_ways(const RigShape& r, const std::string& what) {
  const Skeleton named = biped(r);
  const HumanoidMap ahead = classify(nameless(named));
  expect_sides(named, ahead, what + " facing +Z");
  EXPECT_FALSE(warns(ahead, "facing cues disagree")) << what;
  const HumanoidMap back = classify(test::turned(nameless(named), 180.0f));
  expect_sides(named, back, what + " facing -Z");
  EXPECT_LT(back.forward.z, -0.9f) << what;
}

// The hock of a three-segment leg bends backward: the knee above it decides, not the hock.
TEST(ClassifierSides, DigitigradeLegsWithoutToesOrFace) {
  RigShape r;
  r.digitigrade = true;
  expect_sides_both_ways(r, "digitigrade biped");
}

TEST(ClassifierSides, KneesAlone) {
  RigShape r;
  r.knee_bend = 0.03f;
  expect_sides_both_ways(r, "plain legs, bent knees");
}

TEST(ClassifierSides, ElbowsAlone) {
  RigShape r;
  r.elbow_back = 0.03f;
  expect_sides_both_ways(r, "straight legs, elbows bent backward");
}

TEST(ClassifierSides, ThumbsAlone) {
  RigShape r;
  r.thumb = 0.05f;
  expect_sides_both_ways(r, "straight legs, thumbs forward");
}

// Toes forward and a digitigrade leg agree with each other: no warning, the sides hold.
TEST(ClassifierSides, DigitigradeLegsWithToes) {
  RigShape r;
  r.digitigrade = true;
  r.toes = 0.12f;
  expect_sides_both_ways(r, "digitigrade biped with toes");
}

// Toes one way, the face, the knees and the thumbs the other: the best-weighted answer wins (the
// face, knees and thumbs), and the rig is marked low-confidence with the cues named.
TEST(ClassifierSides, DisagreeingCuesWarn) {
  RigShape r;
  r.toes = -0.12f;  // toes pointing backward (a foot rotated wrongly in the rest pose)
  r.face = 0.08f;
  r.knee_bend = 0.03f;
  r.thumb = 0.05f;
  const Skeleton named = biped(r);
  for (float turn : {0.0f, 180.0f}) {
    const HumanoidMap m = classify(test::turned(nameless(named), turn));
    expect_sides(named, m, "disagreeing cues, turned " + std::to_string(int(turn)));
    EXPECT_TRUE(warns(m, "facing cues disagree")) << "turned " << turn;
    EXPECT_TRUE(warns(m, "toes")) << "turned " << turn;
    EXPECT_TRUE(m.sides.low_confidence);
    bool toes_against = false;
    for (const auto& v : m.sides.votes) toes_against = toes_against || (v.cue == "toes" && !v.agrees);
    EXPECT_TRUE(toes_against);
  }
}

// Agreeing cues give a confident side; the knee's vote is recorded; every filled slot has a
// confidence in 0..1 and at least one cue that chose it.
TEST(ClassifierSides, ConfidencePerSlotAndSide) {
  RigShape r;
  r.digitigrade = true;
  r.thumb = 0.05f;
  const HumanoidMap m = classify(nameless(biped(r)));
  ASSERT_TRUE(m.humanoid) << m.reason;
  EXPECT_FALSE(m.sides.low_confidence);
  EXPECT_GT(m.sides.confidence, 0.5f);
  EXPECT_GT(m.sides.arms, 0.5f);
  EXPECT_GT(m.sides.legs, 0.5f);
  bool knees = false;
  for (const auto& v : m.sides.votes) knees = knees || (v.cue == "knees" && v.agrees);
  EXPECT_TRUE(knees);
  for (size_t i = 0; i < kSlotCount; ++i) {
    if (m.nodes[i] < 0) continue;
    EXPECT_GE(m.evidence[i].confidence, 0.0f) << slot_name(slot_at(i));
    EXPECT_LE(m.evidence[i].confidence, 1.0f) << slot_name(slot_at(i));
    EXPECT_FALSE(m.evidence[i].chose.empty()) << slot_name(slot_at(i));
  }
  // A default facing (no cue at all) leaves the sides unconfident.
  const HumanoidMap blind = classify(nameless(biped(RigShape{})));
  ASSERT_TRUE(blind.humanoid) << blind.reason;
  EXPECT_EQ(blind.sides.facing_from, "default");
  EXPECT_EQ(blind.sides.confidence, 0.0f);
}

bool has(const std::string& text, const std::string& words) { return text.find(words) != std::string::npos; }

// --explain on corpus files: a humanoid's slots with their cues and the facing votes; a missing
// optional slot says what was looked for; a refusal says what was looked for and where.
TEST(ClassifierSides, ExplainSaysWhy) {
  if (!test::corpus_dir()) GTEST_SKIP() << "EMBODY_CORPUS not set";
  int humanoids = 0, refusals = 0, missing = 0;
  for (const auto& a : test::corpus_avatars()) {
    const HumanoidMap m = classify(a.skeleton);
    const std::string text = explain_classification(a.stem, a.skeleton, m);
    if (m.humanoid) {
      ++humanoids;
      EXPECT_TRUE(has(text, "  hips = '")) << text;
      EXPECT_TRUE(has(text, "    + chain: ") || has(text, "    + name: the file's VRM")) << text;
      EXPECT_TRUE(has(text, "facing from ")) << text;
      if (m.sides.facing_from != "default") {
        EXPECT_TRUE(has(text, "    vote ")) << text;
      }
      if (!m.has(Slot::leftToes) || !m.has(Slot::neck) || !m.has(Slot::leftShoulder)) {
        ++missing;
        EXPECT_TRUE(has(text, "  not found: ")) << text;
      }
    } else {
      ++refusals;
      EXPECT_TRUE(has(text, "not humanoid: " + m.reason)) << text;
      EXPECT_TRUE(has(text, "  not found: refused: ")) << text;
    }
  }
  EXPECT_GT(humanoids, 0);
  EXPECT_GT(refusals, 0);
  std::printf("[explain] %d humanoids (%d with a missing optional slot), %d refusals explained\n", humanoids, missing,
              refusals);
}

}  // namespace
}  // namespace embody
