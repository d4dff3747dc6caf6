// The classifier on hands as tool chains write them (issue 15): finger chains that start at a
// metacarpal (UE5 mannequin, Blender Rigify), VRM maps that leave optional finger bones out, and
// hands without fingers of the usual kind. Every rig is built in memory the way its tool exports
// it (names, helper and end bones, centimetres under a scaled root); each kind that structure alone
// can tell is checked again with its names erased.
#include <embody/recognize/classifier.hpp>
#include <embody/recognize/bone_lexicon.hpp>

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "skeleton_variants.hpp"
#include "synthetic_rig.hpp"

namespace embody {
namespace {

using test::Bone;
using test::name_at;

// The names of one tool's body bones; "%" becomes the side word.
struct BodyNames {
  std::string root, pelvis, spine1, spine2, chest, neck, head, head_end;
  std::string left, right;
  std::string clavicle, upper, lower, hand, thigh, calf, foot, toes, toes_end;
};

std::string sided(std::string n, const std::string& side) {
  if (auto p = n.find('%'); p != std::string::npos) n.replace(p, 1, side);
  return n;
}

// A standing T-pose body in metres (Y up, facing +Z, left at +X) with no fingers; `hand` adds each
// hand's bones (s = +1 left, -1 right) under the bone it is given.
using HandMaker = std::function<void(std::vector<Bone>&, float s, const std::string& side, const std::string& hand)>;

std::vector<Bone> body(const BodyNames& nm, const HandMaker& hand) {
  std::vector<Bone> v = {
      {nm.root, "", {0.0f, 0.0f, 0.0f}},
      {nm.pelvis, nm.root, {0.0f, 1.0f, 0.0f}},
      {nm.spine1, nm.pelvis, {0.0f, 1.08f, 0.0f}},
      {nm.spine2, nm.spine1, {0.0f, 1.2f, 0.0f}},
      {nm.chest, nm.spine2, {0.0f, 1.32f, 0.0f}},
      {nm.neck, nm.chest, {0.0f, 1.5f, 0.0f}},
      {nm.head, nm.neck, {0.0f, 1.6f, 0.01f}},
  };
  if (!nm.head_end.empty()) v.push_back({nm.head_end, nm.head, {0.0f, 1.78f, 0.01f}});
  for (float s : {1.0f, -1.0f}) {
    const std::string& side = s > 0 ? nm.left : nm.right;
    auto n = [&](const std::string& k) { return sided(k, side); };
    v.push_back({n(nm.thigh), nm.pelvis, {s * 0.09f, 0.95f, 0.0f}});
    v.push_back({n(nm.calf), n(nm.thigh), {s * 0.09f, 0.52f, 0.01f}});
    v.push_back({n(nm.foot), n(nm.calf), {s * 0.09f, 0.08f, -0.02f}});
    v.push_back({n(nm.toes), n(nm.foot), {s * 0.09f, 0.02f, 0.1f}});
    if (!nm.toes_end.empty()) v.push_back({n(nm.toes_end), n(nm.toes), {s * 0.09f, 0.02f, 0.16f}});
    std::string up_parent = nm.chest;
    if (!nm.clavicle.empty()) {
      v.push_back({n(nm.clavicle), nm.chest, {s * 0.03f, 1.45f, 0.0f}});
      up_parent = n(nm.clavicle);
    }
    v.push_back({n(nm.upper), up_parent, {s * 0.15f, 1.45f, 0.0f}});
    v.push_back({n(nm.lower), n(nm.upper), {s * 0.42f, 1.45f, 0.0f}});
    if (!nm.hand.empty()) {
      v.push_back({n(nm.hand), n(nm.lower), {s * 0.68f, 1.45f, 0.0f}});
      hand(v, s, side, n(nm.hand));
    } else {
      hand(v, s, side, n(nm.lower));
    }
  }
  return v;
}

// Knuckle rows: where each finger's proximal bone starts (metres past the wrist at x = 0.68) and
// its depth; thumb first. Phalanges 3.5, 2.5, 2 cm long.
constexpr float kKnuckleX[5] = {0.03f, 0.09f, 0.095f, 0.09f, 0.08f};
constexpr float kKnuckleZ[5] = {0.05f, 0.03f, 0.01f, -0.01f, -0.03f};
constexpr float kWrist = 0.68f;

void phalanges(std::vector<Bone>& v, float s, int f, const std::vector<std::string>& names, const std::string& parent) {
  float x = kWrist + kKnuckleX[f];
  const float y = f == 0 ? 1.42f : 1.45f;
  const float len[] = {0.035f, 0.025f, 0.02f, 0.015f};
  std::string p = parent;
  for (size_t i = 0; i < names.size(); ++i) {
    v.push_back({names[i], p, {s * x, y, kKnuckleZ[f]}});
    x += len[i];
    p = names[i];
  }
}

// UE5 mannequin (Manny/Quinn as exported to glTF): centimetres under a 0.01-scaled root, a
// metacarpal for index..pinky, the thumb straight from the hand, weighted leaf phalanges, twist
// bones beside the limbs and IK bones under the root.
const BodyNames kUe5 = {"root", "pelvis", "spine_01", "spine_02", "spine_04", "neck_01", "head", "",
                        "l", "r", "clavicle_%", "upperarm_%", "lowerarm_%", "hand_%", "thigh_%", "calf_%",
                        "foot_%", "ball_%", ""};

void ue5_hand(std::vector<Bone>& v, float s, const std::string& side, const std::string& hand) {
  const char* kinds[] = {"thumb", "index", "middle", "ring", "pinky"};
  for (int f = 0; f < 5; ++f) {
    std::string k = kinds[f];
    std::vector<std::string> ph = {k + "_01_" + side, k + "_02_" + side, k + "_03_" + side};
    if (f == 0) {
      phalanges(v, s, f, ph, hand);
      continue;
    }
    std::string meta = k + "_metacarpal_" + side;
    v.push_back({meta, hand, {s * (kWrist + 0.02f), 1.45f, 0.6f * kKnuckleZ[f]}});
    phalanges(v, s, f, ph, meta);
  }
}

Skeleton ue5_mannequin() {
  std::vector<Bone> v = body(kUe5, ue5_hand);
  for (std::string side : {"l", "r"}) {
    float s = side == "l" ? 1.0f : -1.0f;
    v.push_back({"upperarm_twist_01_" + side, "upperarm_" + side, {s * 0.25f, 1.45f, 0.0f}});
    v.push_back({"lowerarm_twist_01_" + side, "lowerarm_" + side, {s * 0.6f, 1.45f, 0.0f}});
  }
  v.push_back({"ik_hand_root", "root", {0.0f, 0.0f, 0.0f}});
  v.push_back({"ik_hand_gun", "ik_hand_root", {-0.68f, 1.45f, 0.0f}});
  for (auto& b : v) b.world *= 100.0f;  // centimetres
  Transform cm;
  cm.scale = vec3(0.01f);
  return test::wrapped(test::build(v), {cm});
}

// Blender Rigify deform bones as the glTF exporter writes them (deform bones only, each under its
// nearest deform ancestor, below Blender's "Armature" node): palm.01..04 under the hand, the
// thumb and the index on palm.01, one finger on each other palm bone, leaf phalanges weighted.
const BodyNames kRigify = {"DEF-root", "DEF-spine", "DEF-spine.001", "DEF-spine.002", "DEF-spine.003",
                           "DEF-spine.004", "DEF-spine.006", "", ".L", ".R", "DEF-shoulder%",
                           "DEF-upper_arm%", "DEF-forearm%", "DEF-hand%", "DEF-thigh%", "DEF-shin%",
                           "DEF-foot%", "DEF-toe%", ""};

void rigify_hand(std::vector<Bone>& v, float s, const std::string& side, const std::string& hand) {
  const char* kinds[] = {"thumb", "f_index", "f_middle", "f_ring", "f_pinky"};
  for (int p = 1; p <= 4; ++p)
    v.push_back({"DEF-palm.0" + std::to_string(p) + side, hand, {s * (kWrist + 0.01f), 1.45f, 0.6f * kKnuckleZ[p]}});
  for (int f = 0; f < 5; ++f) {
    std::string k = std::string("DEF-") + kinds[f];
    std::string palm = "DEF-palm.0" + std::to_string(f == 0 ? 1 : f) + side;
    phalanges(v, s, f, {k + ".01" + side, k + ".02" + side, k + ".03" + side}, palm);
  }
}

Skeleton rigify() {
  BodyNames nm = kRigify;
  std::vector<Bone> v = body(nm, rigify_hand);
  Skeleton sk = test::build(v);
  sk.nodes[0].is_joint = false;  // Blender's Armature object node, not a bone
  sk.nodes[0].name = "Armature";
  return sk;
}

void expect_fingers(const Skeleton& names, const HumanoidMap& m, const std::vector<std::string>& left,
                    const std::vector<std::string>& right) {
  ASSERT_TRUE(m.humanoid) << m.reason;
  for (int f = 0; f < 5; ++f) {
    EXPECT_EQ(name_at(names, m, slot_at(index(Slot::leftThumb) + f)), left[f]) << "left finger " << f;
    EXPECT_EQ(name_at(names, m, slot_at(index(Slot::rightThumb) + f)), right[f]) << "right finger " << f;
  }
}

// ---- 1. metacarpals ------------------------------------------------------------------------------

TEST(ClassifierHands, MetacarpalNamesSayTheFinger) {
  for (const char* n : {"Index_Metacarpal_L", "metacarpal_middle", "ring_meta", "index_metacarpal_l"}) {
    BoneName b = analyze_bone_name(n);
    EXPECT_TRUE(b.metacarpal) << n;
    EXPECT_NE(b.part, BonePart::finger) << n;  // the finger it names, not "some finger"
    EXPECT_GE(b.part, BonePart::thumb) << n;
  }
  EXPECT_EQ(analyze_bone_name("metacarpal_middle").part, BonePart::middle);
  EXPECT_EQ(analyze_bone_name("Index_Metacarpal_L").side, NameSide::left);
  EXPECT_FALSE(analyze_bone_name("index_01_l").metacarpal);
}

const std::vector<std::string> kUe5Left = {"thumb_01_l", "index_01_l", "middle_01_l", "ring_01_l", "pinky_01_l"};
const std::vector<std::string> kUe5Right = {"thumb_01_r", "index_01_r", "middle_01_r", "ring_01_r", "pinky_01_r"};

TEST(ClassifierHands, Ue5MetacarpalsAreNotTheFingers) {
  Skeleton sk = ue5_mannequin();
  HumanoidMap m = classify(sk);
  expect_fingers(sk, m, kUe5Left, kUe5Right);
  EXPECT_EQ(name_at(sk, m, Slot::leftHand), "hand_l");
}

TEST(ClassifierHands, Ue5MetacarpalsByStructure) {
  Skeleton sk = ue5_mannequin();
  HumanoidMap m = classify(test::with_meaningless_names(sk));
  expect_fingers(sk, m, kUe5Left, kUe5Right);
}

const std::vector<std::string> kRigifyLeft = {"DEF-thumb.01.L", "DEF-f_index.01.L", "DEF-f_middle.01.L",
                                              "DEF-f_ring.01.L", "DEF-f_pinky.01.L"};
const std::vector<std::string> kRigifyRight = {"DEF-thumb.01.R", "DEF-f_index.01.R", "DEF-f_middle.01.R",
                                               "DEF-f_ring.01.R", "DEF-f_pinky.01.R"};

TEST(ClassifierHands, RigifyPalmBones) {
  Skeleton sk = rigify();
  HumanoidMap m = classify(sk);
  expect_fingers(sk, m, kRigifyLeft, kRigifyRight);
  EXPECT_EQ(name_at(sk, m, Slot::leftHand), "DEF-hand.L");
}

TEST(ClassifierHands, RigifyPalmBonesByStructure) {
  Skeleton sk = rigify();
  HumanoidMap m = classify(test::with_meaningless_names(sk));
  expect_fingers(sk, m, kRigifyLeft, kRigifyRight);
}

// ---- 2. VRM maps without some finger bones -------------------------------------------------------

// VRoid Studio's export: J_Bip_ names, three phalanges and an unweighted _end bone per finger.
const BodyNames kVroid = {"Root", "J_Bip_C_Hips", "J_Bip_C_Spine", "J_Bip_C_Chest", "J_Bip_C_UpperChest",
                          "J_Bip_C_Neck", "J_Bip_C_Head", "J_Bip_C_Head_end", "L", "R", "J_Bip_%_Shoulder",
                          "J_Bip_%_UpperArm", "J_Bip_%_LowerArm", "J_Bip_%_Hand", "J_Bip_%_UpperLeg",
                          "J_Bip_%_LowerLeg", "J_Bip_%_Foot", "J_Bip_%_ToeBase", "J_Bip_%_ToeBase_end"};
const char* kVroidFingers[] = {"Thumb", "Index", "Middle", "Ring", "Little"};

void vroid_hand(std::vector<Bone>& v, float s, const std::string& side, const std::string& hand) {
  for (int f = 0; f < 5; ++f) {
    std::string k = std::string("J_Bip_") + side + "_" + kVroidFingers[f];
    phalanges(v, s, f, {k + "1", k + "2", k + "3", k + "3_end"}, hand);
  }
}

// The skeleton with its VRM humanoid map: every bone but those `leave_out` says to omit.
Skeleton vroid(int version, const std::function<bool(const std::string& vrm_bone)>& leave_out) {
  Skeleton sk = test::build(body(kVroid, vroid_hand));
  sk.nodes[0].is_joint = false;
  for (auto& n : sk.nodes)
    if (n.name.size() > 4 && n.name.compare(n.name.size() - 4, 4, "_end") == 0) n.weighted = 0;
  VrmHumanoid vrm;
  vrm.version = version;
  auto node = [&](const std::string& name) {
    for (size_t i = 0; i < sk.nodes.size(); ++i)
      if (sk.nodes[i].name == name) return static_cast<int>(i);
    return -1;
  };
  auto put = [&](const std::string& bone, const std::string& name) {
    if (!leave_out(bone)) vrm.bones[bone] = node(name);
  };
  put("hips", "J_Bip_C_Hips");
  put("spine", "J_Bip_C_Spine");
  put("chest", "J_Bip_C_Chest");
  put("upperChest", "J_Bip_C_UpperChest");
  put("neck", "J_Bip_C_Neck");
  put("head", "J_Bip_C_Head");
  const std::pair<const char*, const char*> limbs[] = {
      {"Shoulder", "Shoulder"}, {"UpperArm", "UpperArm"}, {"LowerArm", "LowerArm"}, {"Hand", "Hand"},
      {"UpperLeg", "UpperLeg"}, {"LowerLeg", "LowerLeg"}, {"Foot", "Foot"},         {"Toes", "ToeBase"}};
  for (std::string side : {"left", "right"}) {
    std::string s = side == "left" ? "L" : "R";
    for (auto [bone, name] : limbs) put(side + bone, "J_Bip_" + s + "_" + name);
    for (int f = 0; f < 5; ++f) {
      std::string k = std::string("J_Bip_") + s + "_" + kVroidFingers[f];
      // VRM 1.0 calls the thumb's first bone its metacarpal, 0.x its proximal.
      std::string first = f == 0 && version == 1 ? "Metacarpal" : "Proximal";
      std::string second = f == 0 && version == 1 ? "Proximal" : "Intermediate";
      put(side + kVroidFingers[f] + first, k + "1");
      put(side + kVroidFingers[f] + second, k + "2");
      put(side + kVroidFingers[f] + "Distal", k + "3");
    }
  }
  sk.vrm = vrm;
  return sk;
}

std::vector<std::string> vroid_fingers(const std::string& side) {
  std::vector<std::string> out;
  for (const char* f : kVroidFingers) out.push_back(std::string("J_Bip_") + side + "_" + f + "1");
  return out;
}

TEST(ClassifierHands, Vrm0MapWithoutThumbs) {
  Skeleton sk = vroid(0, [](const std::string& b) { return b.find("Thumb") != std::string::npos; });
  HumanoidMap m = classify(sk);
  expect_fingers(sk, m, vroid_fingers("L"), vroid_fingers("R"));
}

TEST(ClassifierHands, Vrm1MapWithoutTheLeftFingers) {
  Skeleton sk = vroid(1, [](const std::string& b) {
    for (const char* f : kVroidFingers)
      if (b.rfind(std::string("left") + f, 0) == 0) return true;
    return false;
  });
  HumanoidMap m = classify(sk);
  expect_fingers(sk, m, vroid_fingers("L"), vroid_fingers("R"));
}

// ---- 3. hands with few fingers -----------------------------------------------------------------

// A low-poly Mixamo-style rig (Auto-Rigger with a reduced finger count): mitten hands with only the
// index rigged, "mixamorig:LeftHandIndex1".."4", the 4th an unweighted end bone. The chain's name
// says which finger it is; it takes that slot and nothing else.
const BodyNames kMixamo = {"Armature", "mixamorig:Hips", "mixamorig:Spine", "mixamorig:Spine1",
                           "mixamorig:Spine2", "mixamorig:Neck", "mixamorig:Head", "mixamorig:HeadTop_End",
                           "Left", "Right", "mixamorig:%Shoulder", "mixamorig:%Arm", "mixamorig:%ForeArm",
                           "mixamorig:%Hand", "mixamorig:%UpLeg", "mixamorig:%Leg", "mixamorig:%Foot",
                           "mixamorig:%ToeBase", "mixamorig:%Toe_End"};

void index_only_hand(std::vector<Bone>& v, float s, const std::string& side, const std::string& hand) {
  std::string k = "mixamorig:" + side + "HandIndex";
  phalanges(v, s, 1, {k + "1", k + "2", k + "3", k + "4"}, hand);
}

TEST(ClassifierHands, LoneNamedFingerTakesItsSlot) {
  Skeleton sk = test::build(body(kMixamo, index_only_hand));
  sk.nodes[0].is_joint = false;
  for (auto& n : sk.nodes)
    if (n.name.find("End") != std::string::npos || n.name.find("Index4") != std::string::npos) n.weighted = 0;
  HumanoidMap m = classify(sk);
  expect_fingers(sk, m, {"-", "mixamorig:LeftHandIndex1", "-", "-", "-"}, {"-", "mixamorig:RightHandIndex1", "-", "-", "-"});
  EXPECT_EQ(name_at(sk, m, Slot::leftHand), "mixamorig:LeftHand");
}

// A blocky Blender character with mitten hands: one chain per hand (mitten -> mitten.001 -> an
// unweighted end tip) bends the whole mitten; no finger is rigged. The hand is still the hand (the
// mitten is no forearm and no finger), and no finger slot is taken: a mitten says no finger.
const BodyNames kBlenderMitten = {"Armature", "hips", "spine", "spine.001", "chest", "neck", "head", "head_end",
                                  "l", "r", "shoulder.%", "upper_arm.%", "forearm.%", "hand.%", "thigh.%", "shin.%",
                                  "foot.%", "toe.%", "toe.%_end"};

void mitten(std::vector<Bone>& v, float s, const std::string& side, const std::string& hand) {
  v.push_back({"mitten." + side, hand, {s * (kWrist + 0.05f), 1.45f, 0.0f}});
  v.push_back({"mitten." + side + ".001", "mitten." + side, {s * (kWrist + 0.11f), 1.45f, 0.0f}});
  v.push_back({"mitten." + side + ".001_end", "mitten." + side + ".001", {s * (kWrist + 0.16f), 1.45f, 0.0f}});
}

void expect_mitten_arms(const Skeleton& names, const HumanoidMap& m) {
  ASSERT_TRUE(m.humanoid) << m.reason;
  for (const char* side : {"l", "r"}) {
    const bool left = side[0] == 'l';
    EXPECT_EQ(name_at(names, m, left ? Slot::leftHand : Slot::rightHand), std::string("hand.") + side);
    EXPECT_EQ(name_at(names, m, left ? Slot::leftLowerArm : Slot::rightLowerArm), std::string("forearm.") + side);
    EXPECT_EQ(name_at(names, m, left ? Slot::leftUpperArm : Slot::rightUpperArm), std::string("upper_arm.") + side);
    EXPECT_EQ(name_at(names, m, left ? Slot::leftShoulder : Slot::rightShoulder), std::string("shoulder.") + side);
  }
  for (int f = 0; f < 5; ++f) {
    EXPECT_FALSE(m.has(slot_at(index(Slot::leftThumb) + f))) << "left finger " << f;
    EXPECT_FALSE(m.has(slot_at(index(Slot::rightThumb) + f))) << "right finger " << f;
  }
}

Skeleton mitten_rig() {
  Skeleton sk = test::build(body(kBlenderMitten, mitten));
  sk.nodes[0].is_joint = false;
  for (auto& n : sk.nodes)
    if (n.name.size() > 4 && n.name.compare(n.name.size() - 4, 4, "_end") == 0) n.weighted = 0;
  return sk;
}

TEST(ClassifierHands, MittenChainKeepsTheHand) {
  Skeleton sk = mitten_rig();
  expect_mitten_arms(sk, classify(sk));
}

TEST(ClassifierHands, MittenChainKeepsTheHandByStructure) {
  Skeleton named = mitten_rig();
  expect_mitten_arms(named, classify(test::with_meaningless_names(named)));
}

// ---- 4. arms that end at the forearm -------------------------------------------------------------

// A low-poly game character (Blender export of a blocky rig, hands modelled into the forearm's
// mesh): clavicle -> upper arm -> forearm -> forearm_end, the end tip unweighted. No hand bone.
const BodyNames kLowPoly = {"Armature", "hips", "spine", "spine.001", "chest", "neck", "head", "head_end",
                            "l", "r", "clavicle.%", "upperarm.%", "lowerarm.%", "", "thigh.%", "shin.%",
                            "foot.%", "toe.%", "toe.%_end"};

void forearm_end(std::vector<Bone>& v, float s, const std::string&, const std::string& forearm) {
  v.push_back({forearm + "_end", forearm, {s * kWrist, 1.45f, 0.0f}});
}

void nothing_after(std::vector<Bone>&, float, const std::string&, const std::string&) {}

Skeleton low_poly(bool clavicle, bool end_tip) {
  BodyNames nm = kLowPoly;
  if (!clavicle) nm.clavicle.clear();
  Skeleton sk = test::build(body(nm, end_tip ? HandMaker(forearm_end) : HandMaker(nothing_after)));
  sk.nodes[0].is_joint = false;
  for (auto& n : sk.nodes)
    if (n.name.size() > 4 && n.name.compare(n.name.size() - 4, 4, "_end") == 0) n.weighted = 0;
  return sk;
}

void expect_arms_without_hands(const Skeleton& names, const HumanoidMap& m, bool clavicle) {
  ASSERT_TRUE(m.humanoid) << m.reason;
  EXPECT_EQ(name_at(names, m, Slot::leftShoulder), clavicle ? "clavicle.l" : "-");
  EXPECT_EQ(name_at(names, m, Slot::leftUpperArm), "upperarm.l");
  EXPECT_EQ(name_at(names, m, Slot::leftLowerArm), "lowerarm.l");
  EXPECT_EQ(name_at(names, m, Slot::leftHand), "-");
  EXPECT_EQ(name_at(names, m, Slot::rightShoulder), clavicle ? "clavicle.r" : "-");
  EXPECT_EQ(name_at(names, m, Slot::rightUpperArm), "upperarm.r");
  EXPECT_EQ(name_at(names, m, Slot::rightLowerArm), "lowerarm.r");
  EXPECT_EQ(name_at(names, m, Slot::rightHand), "-");
  bool warned = false;
  for (const auto& w : m.warnings) warned = warned || w.find("leftHand, rightHand") != std::string::npos;
  EXPECT_TRUE(warned) << "the missing hands are named in the warnings";
}

TEST(ClassifierHands, ForearmEndTipIsNoHand) {
  for (bool clavicle : {true, false}) {
    Skeleton sk = low_poly(clavicle, true);
    SCOPED_TRACE(clavicle ? "with clavicles" : "without clavicles");
    expect_arms_without_hands(sk, classify(sk), clavicle);
  }
}

TEST(ClassifierHands, ForearmEndTipIsNoHandByStructure) {
  for (bool clavicle : {true, false}) {
    Skeleton sk = low_poly(clavicle, true);
    SCOPED_TRACE(clavicle ? "with clavicles" : "without clavicles");
    expect_arms_without_hands(sk, classify(test::with_meaningless_names(sk)), clavicle);
  }
}

// Nothing at all after the forearm: its length is unknown. The names say it is the forearm; by
// structure alone, a first bone less than half the next one is a clavicle (two bones alone could be
// a clavicle and an upper arm: no test).
TEST(ClassifierHands, ArmEndingAtTheForearmWithoutTip) {
  for (bool clavicle : {true, false}) {
    Skeleton sk = low_poly(clavicle, false);
    SCOPED_TRACE(clavicle ? "with clavicles" : "without clavicles");
    expect_arms_without_hands(sk, classify(sk), clavicle);
  }
  Skeleton sk = low_poly(true, false);
  expect_arms_without_hands(sk, classify(test::with_meaningless_names(sk)), true);
}

// An arm cut off after the upper arm is no arm without a hand: the refusal names the arm's slots.
TEST(ClassifierHands, MissingArmStaysRefusedByName) {
  std::vector<Bone> v;
  for (const auto& b : body(kLowPoly, nothing_after))
    if (b.name != "lowerarm.r") v.push_back(b);
  Skeleton sk = test::build(v);
  sk.nodes[0].is_joint = false;
  HumanoidMap m = classify(sk);
  EXPECT_FALSE(m.humanoid);
  EXPECT_EQ(m.reason, "not a two-armed, two-legged, one-headed body: no rightUpperArm, rightLowerArm");
}

// ---- 5. fingers without a hand bone, a thumb beside the hand -------------------------------------

// A low-poly rig (Blender, Rigify-style finger names) whose palm is modelled into the forearm's
// mesh: five finger chains of three phalanges hang straight from the forearm, their first bones
// from one point near its end (the knuckles), the last phalanx's tip an unweighted end bone.
void fingers_on(std::vector<Bone>& v, float s, const std::string& side, const std::string& parent,
                const std::vector<int>& which) {
  const char* kinds[] = {"thumb", "f_index", "f_middle", "f_ring", "f_pinky"};
  for (int f : which) {
    const std::string k = std::string(kinds[f]);
    phalanges(v, s, f, {k + ".01." + side, k + ".02." + side, k + ".03." + side, k + ".03." + side + "_end"}, parent);
  }
}

void fingers_on_forearm(std::vector<Bone>& v, float s, const std::string& side, const std::string& forearm) {
  fingers_on(v, s, side, forearm, {0, 1, 2, 3, 4});
}

Skeleton blender_export(const BodyNames& nm, const HandMaker& hand) {
  Skeleton sk = test::build(body(nm, hand));
  sk.nodes[0].is_joint = false;
  for (auto& n : sk.nodes)
    if (n.name.size() > 4 && n.name.compare(n.name.size() - 4, 4, "_end") == 0) n.weighted = 0;
  return sk;
}

const std::vector<std::string> kLeftFingers = {"thumb.01.l", "f_index.01.l", "f_middle.01.l", "f_ring.01.l", "f_pinky.01.l"};
const std::vector<std::string> kRightFingers = {"thumb.01.r", "f_index.01.r", "f_middle.01.r", "f_ring.01.r", "f_pinky.01.r"};

TEST(ClassifierHands, FingersHangFromTheForearm) {
  const Skeleton sk = blender_export(kLowPoly, fingers_on_forearm);
  for (const Skeleton& s : {sk, test::with_meaningless_names(sk)}) {
    SCOPED_TRACE(&s == &sk ? "named" : "names erased");
    const HumanoidMap m = classify(s);
    expect_arms_without_hands(sk, m, true);
    expect_fingers(sk, m, kLeftFingers, kRightFingers);
  }
}

// A hand bone carries four fingers, the thumb hangs from the forearm beside it (rigs whose thumb
// was parented to the forearm to turn with it).
void thumb_beside_hand(std::vector<Bone>& v, float s, const std::string& side, const std::string& hand) {
  fingers_on(v, s, side, hand, {1, 2, 3, 4});
  fingers_on(v, s, side, "lowerarm." + side, {0});
}

TEST(ClassifierHands, ThumbHangsFromTheForearmBesideTheHand) {
  BodyNames nm = kLowPoly;
  nm.hand = "hand.%";
  const Skeleton sk = blender_export(nm, thumb_beside_hand);
  for (const Skeleton& s : {sk, test::with_meaningless_names(sk)}) {
    SCOPED_TRACE(&s == &sk ? "named" : "names erased");
    const HumanoidMap m = classify(s);
    ASSERT_TRUE(m.humanoid) << m.reason;
    EXPECT_EQ(name_at(sk, m, Slot::leftLowerArm), "lowerarm.l");
    EXPECT_EQ(name_at(sk, m, Slot::leftHand), "hand.l");
    EXPECT_EQ(name_at(sk, m, Slot::rightHand), "hand.r");
    expect_fingers(sk, m, kLeftFingers, kRightFingers);
  }
}

}  // namespace
}  // namespace embody
