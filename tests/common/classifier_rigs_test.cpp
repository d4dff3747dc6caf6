// The classifier on rigs built in memory in the shape of tool chains the corpus lacks: a DAZ
// Genesis-style rig (legs under a pelvis bone below the hip, twist bones inside the arm chain,
// Poser "Shldr" names), the same rig with MMD's Japanese names (full-width digits, 捩 twists),
// and with names that say nothing.
#include <embody/recognize/classifier.hpp>

#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "skeleton_variants.hpp"
#include "synthetic_rig.hpp"

namespace embody {
namespace {

using test::Bone;
using test::build;
using test::genesis_like;
using test::kDaz;
using test::name_at;

// MMD names: 左/右 sides, full-width digits, 捩 twist bones.
const std::map<std::string, std::string> kMmd = {
    {"hip", "\xe3\x82\xbb\xe3\x83\xb3\xe3\x82\xbf\xe3\x83\xbc"},                      // センター
    {"pelvis", "\xe4\xb8\x8b\xe5\x8d\x8a\xe8\xba\xab"},                                // 下半身
    {"spine", "\xe4\xb8\x8a\xe5\x8d\x8a\xe8\xba\xab"},                                 // 上半身
    {"spine2", "\xe4\xb8\x8a\xe5\x8d\x8a\xe8\xba\xab\xef\xbc\x92"},                    // 上半身２
    {"chest", "\xe4\xb8\x8a\xe5\x8d\x8a\xe8\xba\xab\xef\xbc\x93"},                    // 上半身３
    {"neck", "\xe9\xa6\x96"},                                                          // 首
    {"head", "\xe9\xa0\xad"},                                                          // 頭
    {"left", "\xe5\xb7\xa6"}, {"right", "\xe5\x8f\xb3"},                               // 左 右
    {"thigh", "%\xe8\xb6\xb3"},                                                        // 足
    {"calf", "%\xe3\x81\xb2\xe3\x81\x96"},                                             // ひざ
    {"foot", "%\xe8\xb6\xb3\xe9\xa6\x96"},                                             // 足首
    {"toes", "%\xe3\x81\xa4\xe3\x81\xbe\xe5\x85\x88"},                                 // つま先
    {"collar", "%\xe8\x82\xa9"},                                                       // 肩
    {"upper", "%\xe8\x85\x95"},                                                        // 腕
    {"upper_twist", "%\xe8\x85\x95\xe6\x8d\xa9"},                                      // 腕捩
    {"lower", "%\xe3\x81\xb2\xe3\x81\x98"},                                            // ひじ
    {"lower_twist", "%\xe6\x89\x8b\xe6\x8d\xa9"},                                      // 手捩
    {"hand", "%\xe6\x89\x8b\xe9\xa6\x96"},                                             // 手首
    {"thumb", "%\xe8\xa6\xaa\xe6\x8c\x87\xef\xbc\x91"},                                // 親指１
    {"index", "%\xe4\xba\xba\xe6\x8c\x87\xef\xbc\x91"},                                // 人指１
    {"middle", "%\xe4\xb8\xad\xe6\x8c\x87\xef\xbc\x91"},                               // 中指１
    {"ring", "%\xe8\x96\xac\xe6\x8c\x87\xef\xbc\x91"},                                 // 薬指１
    {"little", "%\xe5\xb0\x8f\xe6\x8c\x87\xef\xbc\x91"}};                              // 小指１

// What each slot must be, as keys of the name table (sides expanded).
void expect_genesis_slots(const Skeleton& names, const HumanoidMap& m, const std::map<std::string, std::string>& nm,
                          bool fingers) {
  ASSERT_TRUE(m.humanoid) << m.reason;
  auto side = [&](const std::string& key, bool left) {
    std::string out = nm.at(key);
    out.replace(out.find('%'), 1, nm.at(left ? "left" : "right"));
    return out;
  };
  EXPECT_EQ(name_at(names, m, Slot::hips), nm.at("hip"));
  EXPECT_EQ(name_at(names, m, Slot::spine), nm.at("spine"));
  EXPECT_EQ(name_at(names, m, Slot::chest), nm.at("chest"));
  EXPECT_EQ(name_at(names, m, Slot::neck), nm.at("neck"));
  EXPECT_EQ(name_at(names, m, Slot::head), nm.at("head"));
  for (bool left : {true, false}) {
    EXPECT_EQ(name_at(names, m, left ? Slot::leftShoulder : Slot::rightShoulder), side("collar", left));
    EXPECT_EQ(name_at(names, m, left ? Slot::leftUpperArm : Slot::rightUpperArm), side("upper", left));
    EXPECT_EQ(name_at(names, m, left ? Slot::leftLowerArm : Slot::rightLowerArm), side("lower", left));
    EXPECT_EQ(name_at(names, m, left ? Slot::leftHand : Slot::rightHand), side("hand", left));
    EXPECT_EQ(name_at(names, m, left ? Slot::leftUpperLeg : Slot::rightUpperLeg), side("thigh", left));
    EXPECT_EQ(name_at(names, m, left ? Slot::leftLowerLeg : Slot::rightLowerLeg), side("calf", left));
    EXPECT_EQ(name_at(names, m, left ? Slot::leftFoot : Slot::rightFoot), side("foot", left));
    EXPECT_EQ(name_at(names, m, left ? Slot::leftToes : Slot::rightToes), side("toes", left));
    if (!fingers) continue;
    const char* keys[] = {"thumb", "index", "middle", "ring", "little"};
    for (int f = 0; f < 5; ++f)
      EXPECT_EQ(name_at(names, m, slot_at(index(left ? Slot::leftThumb : Slot::rightThumb) + f)), side(keys[f], left));
  }
  EXPECT_FALSE(m.names_mirrored);
  EXPECT_EQ(m.pose, "T");
}

TEST(ClassifierRigs, DazGenesisStyle) {
  Skeleton sk = genesis_like(kDaz);
  expect_genesis_slots(sk, classify(sk), kDaz, true);
}

TEST(ClassifierRigs, MmdJapaneseNames) {
  Skeleton sk = genesis_like(kMmd);
  expect_genesis_slots(sk, classify(sk), kMmd, true);
}

// Blender Rigify deform bones: every spine bone (neck and head too) is "spine.00N", limbs are
// split into two segments ("upper_arm.L", "upper_arm.L.001"), side pelvis bones beside the legs.
TEST(ClassifierRigs, RigifyDeformBones) {
  std::vector<Bone> v = {
      {"DEF-spine", "", {0.0f, 1.0f, 0.0f}},         {"DEF-spine.001", "DEF-spine", {0.0f, 1.1f, 0.0f}},
      {"DEF-spine.002", "DEF-spine.001", {0.0f, 1.22f, 0.0f}}, {"DEF-spine.003", "DEF-spine.002", {0.0f, 1.34f, 0.0f}},
      {"DEF-spine.004", "DEF-spine.003", {0.0f, 1.5f, 0.0f}}, {"DEF-spine.005", "DEF-spine.004", {0.0f, 1.55f, 0.0f}},
      {"DEF-spine.006", "DEF-spine.005", {0.0f, 1.6f, 0.01f}},
  };
  for (float sx : {1.0f, -1.0f}) {
    std::string s = sx > 0 ? ".L" : ".R";
    v.push_back({"DEF-pelvis" + s, "DEF-spine", {sx * 0.06f, 1.0f, 0.06f}});
    v.push_back({"DEF-thigh" + s, "DEF-spine", {sx * 0.09f, 0.95f, 0.0f}});
    v.push_back({"DEF-thigh" + s + ".001", "DEF-thigh" + s, {sx * 0.09f, 0.73f, 0.005f}});
    v.push_back({"DEF-shin" + s, "DEF-thigh" + s + ".001", {sx * 0.09f, 0.52f, 0.01f}});
    v.push_back({"DEF-shin" + s + ".001", "DEF-shin" + s, {sx * 0.09f, 0.3f, 0.0f}});
    v.push_back({"DEF-foot" + s, "DEF-shin" + s + ".001", {sx * 0.09f, 0.08f, -0.02f}});
    v.push_back({"DEF-toe" + s, "DEF-foot" + s, {sx * 0.09f, 0.01f, 0.12f}});
    v.push_back({"DEF-breast" + s, "DEF-spine.003", {sx * 0.08f, 1.3f, 0.08f}});
    v.push_back({"DEF-shoulder" + s, "DEF-spine.003", {sx * 0.03f, 1.45f, 0.0f}});
    v.push_back({"DEF-upper_arm" + s, "DEF-shoulder" + s, {sx * 0.15f, 1.45f, 0.0f}});
    v.push_back({"DEF-upper_arm" + s + ".001", "DEF-upper_arm" + s, {sx * 0.28f, 1.45f, 0.0f}});
    v.push_back({"DEF-forearm" + s, "DEF-upper_arm" + s + ".001", {sx * 0.42f, 1.45f, 0.0f}});
    v.push_back({"DEF-forearm" + s + ".001", "DEF-forearm" + s, {sx * 0.55f, 1.45f, 0.0f}});
    v.push_back({"DEF-hand" + s, "DEF-forearm" + s + ".001", {sx * 0.68f, 1.45f, 0.0f}});
  }
  Skeleton sk = build(v);
  HumanoidMap m = classify(sk);
  ASSERT_TRUE(m.humanoid) << m.reason;
  const std::map<Slot, std::string> want = {
      {Slot::hips, "DEF-spine"},           {Slot::spine, "DEF-spine.001"},       {Slot::chest, "DEF-spine.003"},
      {Slot::neck, "DEF-spine.004"},       {Slot::head, "DEF-spine.006"},        {Slot::leftShoulder, "DEF-shoulder.L"},
      {Slot::leftUpperArm, "DEF-upper_arm.L"}, {Slot::leftLowerArm, "DEF-forearm.L"}, {Slot::leftHand, "DEF-hand.L"},
      {Slot::rightHand, "DEF-hand.R"},     {Slot::leftUpperLeg, "DEF-thigh.L"},  {Slot::leftLowerLeg, "DEF-shin.L"},
      {Slot::leftFoot, "DEF-foot.L"},      {Slot::leftToes, "DEF-toe.L"},        {Slot::rightFoot, "DEF-foot.R"}};
  for (const auto& [slot, name] : want) EXPECT_EQ(name_at(sk, m, slot), name) << slot_name(slot);
}

TEST(ClassifierRigs, NamesThatSayNothingStillFindTheBody) {
  Skeleton named = genesis_like(kDaz);
  Skeleton sk = test::with_meaningless_names(named);
  HumanoidMap m = classify(sk);
  ASSERT_TRUE(m.humanoid) << m.reason;
  // Structure and geometry alone: the required slots and the anatomical sides.
  EXPECT_EQ(name_at(named, m, Slot::hips), "hip");
  EXPECT_EQ(name_at(named, m, Slot::head), "head");
  EXPECT_EQ(name_at(named, m, Slot::leftHand), "lHand");
  EXPECT_EQ(name_at(named, m, Slot::rightHand), "rHand");
  EXPECT_EQ(name_at(named, m, Slot::leftUpperLeg), "lThighBend");
  EXPECT_EQ(name_at(named, m, Slot::rightFoot), "rFoot");
}

TEST(ClassifierRigs, MirroredNamesAreReportedNotBelieved) {
  Skeleton named = genesis_like(kDaz);
  Skeleton sk = test::with_mirrored_names(named);  // "lHand" now sits on the avatar's right
  HumanoidMap m = classify(sk);
  ASSERT_TRUE(m.humanoid) << m.reason;
  EXPECT_TRUE(m.names_mirrored);
  EXPECT_EQ(name_at(named, m, Slot::leftHand), "lHand");
  EXPECT_EQ(name_at(named, m, Slot::leftUpperLeg), "lThighBend");
}

TEST(ClassifierRigs, FacingMinusZKeepsSides) {
  Skeleton sk = test::turned(genesis_like(kDaz), 180.0f);  // faces -Z: its left is now -X
  HumanoidMap m = classify(sk);
  ASSERT_TRUE(m.humanoid) << m.reason;
  EXPECT_NEAR(m.forward.z, -1.0f, 1e-3f);
  EXPECT_EQ(name_at(sk, m, Slot::leftHand), "lHand");
  EXPECT_FALSE(m.names_mirrored);
}

}  // namespace
}  // namespace embody
