// The classifier on rigs whose torso and legs come out of their tools in shapes the corpus lacks:
// legs that hang from a floor-level root beside the hips, real bones without skin weight (IK feet,
// rigid meshes parented to bones), unnamed rigs posed with an arm above the head, stride and
// long-legged rest poses, a numbered spine chain whose last bone is the head beside a "forehead".
// Every rig is built in memory the way its tool writes it; a names-erased copy checks that
// structure alone finds the same body where it can.
#include <embody/recognize/classifier.hpp>

#include <embody/recognize/bone_lexicon.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "skeleton_variants.hpp"
#include "synthetic_rig.hpp"

namespace embody {
namespace {

using test::Bone;
using test::build;
using test::name_at;

// Bone names of one rig, "%" standing for the side word where a key has one.
using Names = std::map<std::string, std::string>;

std::string sided(const Names& nm, const std::string& key, bool left) {
  std::string out = nm.at(key);
  auto p = out.find('%');
  if (p != std::string::npos) out.replace(p, 1, nm.at(left ? "left" : "right"));
  return out;
}

// A standing T-pose body (metres, Y up, facing +Z, left at +X). `root` (a floor-level bone) is
// added when named; the thighs hang from `nm["legs_on"]` ("hips" or "root"), the hands carry
// five fingers of two bones each, head and toes end in unweighted end bones.
std::vector<Bone> body(const Names& nm) {
  std::vector<Bone> v;
  const bool has_root = nm.count("root") > 0;
  if (has_root) v.push_back({nm.at("root"), "", {0.0f, 0.0f, 0.0f}});
  v.push_back({nm.at("hips"), has_root ? nm.at("root") : "", {0.0f, 1.0f, 0.0f}});
  v.push_back({nm.at("spine"), nm.at("hips"), {0.0f, 1.1f, 0.0f}});
  v.push_back({nm.at("chest"), nm.at("spine"), {0.0f, 1.3f, 0.0f}});
  v.push_back({nm.at("neck"), nm.at("chest"), {0.0f, 1.5f, 0.0f}});
  v.push_back({nm.at("head"), nm.at("neck"), {0.0f, 1.6f, 0.01f}});
  v.push_back({nm.at("head") + "_end", nm.at("head"), {0.0f, 1.78f, 0.01f}});
  const std::string legs_on = nm.count("legs_on") ? nm.at(nm.at("legs_on")) : nm.at("hips");
  for (bool left : {true, false}) {
    const float s = left ? 1.0f : -1.0f;
    auto n = [&](const std::string& key) { return sided(nm, key, left); };
    v.push_back({n("thigh"), legs_on, {s * 0.09f, 0.95f, 0.0f}});
    v.push_back({n("calf"), n("thigh"), {s * 0.09f, 0.52f, 0.01f}});
    v.push_back({n("foot"), n("calf"), {s * 0.09f, 0.08f, -0.02f}});
    v.push_back({n("toes"), n("foot"), {s * 0.09f, 0.01f, 0.12f}});
    v.push_back({n("toes") + "_end", n("toes"), {s * 0.09f, 0.01f, 0.2f}});
    v.push_back({n("collar"), nm.at("chest"), {s * 0.03f, 1.45f, 0.0f}});
    v.push_back({n("upper"), n("collar"), {s * 0.15f, 1.45f, 0.0f}});
    v.push_back({n("lower"), n("upper"), {s * 0.42f, 1.45f, 0.0f}});
    v.push_back({n("hand"), n("lower"), {s * 0.68f, 1.45f, 0.0f}});
    const char* fingers[] = {"thumb", "index", "middle", "ring", "little"};
    const float z[] = {0.05f, 0.025f, 0.0f, -0.02f, -0.04f};
    for (int f = 0; f < 5; ++f) {
      const float x = f == 0 ? 0.71f : 0.76f, y = f == 0 ? 1.43f : 1.45f;
      v.push_back({n(fingers[f]), n("hand"), {s * x, y, z[f]}});
      v.push_back({n(fingers[f]) + "2", n(fingers[f]), {s * (x + 0.03f), y, z[f]}});
    }
  }
  return v;
}

// End bones ("_end") carry no weight, as every exporter writes them.
Skeleton built(const std::vector<Bone>& v) {
  Skeleton sk = build(v);
  for (auto& n : sk.nodes)
    if (n.name.size() > 4 && n.name.compare(n.name.size() - 4, 4, "_end") == 0) n.weighted = 0;
  return sk;
}

// What Blender's and Maya's FBX exports put above the bones: an "Armature" node (not a joint)
// with a centimetre-to-metre 0.01 scale and, for a Z-up scene, a -90 degree turn about X; the
// bones' own translations are then centimetres in Z-up. The body ends where it was.
Skeleton in_armature(Skeleton sk, bool z_up) {
  const Transform net = test::rotation_about({1, 0, 0}, z_up ? -90.0f : 0.0f);
  const quat undo = glm::inverse(net.rotation);
  for (auto& n : sk.nodes) {
    n.rest.translation = (undo * n.rest.translation) * 100.0f;
    n.rest_local = n.rest.matrix();
  }
  const Bounds bounds = sk.bounds;
  const float height = sk.height;
  Transform armature = net;
  armature.scale = vec3(0.01f);
  sk = test::wrapped(std::move(sk), {armature});
  sk.nodes.back().name = "Armature";
  sk.bounds = bounds;
  sk.height = height;
  return sk;
}

int node_named(const Skeleton& sk, const std::string& name) {
  for (size_t i = 0; i < sk.nodes.size(); ++i)
    if (sk.nodes[i].name == name) return static_cast<int>(i);
  return -1;
}

// A robot or an armoured figure: rigid meshes parented to the bones (each bone carries one mesh
// node, "Cube.###" as Blender names them), so no vertex is weighted to any joint; glTF keeps the
// skin's joint list, and no end bones.
Skeleton with_rigid_meshes(const std::vector<Bone>& v) {
  std::vector<Bone> bones;
  for (const auto& b : v)
    if (b.name.size() < 4 || b.name.compare(b.name.size() - 4, 4, "_end") != 0) bones.push_back(b);
  Skeleton sk = build(bones);
  const size_t joints = sk.nodes.size();
  for (size_t i = 0; i < joints; ++i) {
    sk.nodes[i].weighted = 0;
    SkeletonNode mesh;
    char buf[32];
    std::snprintf(buf, sizeof buf, "Cube.%03zu", i);
    mesh.name = buf;
    mesh.mesh = static_cast<int>(i);
    mesh.parent = static_cast<int>(i);
    sk.nodes[i].children.push_back(static_cast<int>(sk.nodes.size()));
    sk.nodes.push_back(mesh);
  }
  sk.update_world();
  return sk;
}

// The body slots of `body` (both sides, fingers' first bones), checked by the names of `named`
// (the same rig before its names were erased).
void expect_body(const Skeleton& named, const HumanoidMap& m, const Names& nm) {
  ASSERT_TRUE(m.humanoid) << m.reason;
  EXPECT_EQ(name_at(named, m, Slot::hips), nm.at("hips"));
  EXPECT_EQ(name_at(named, m, Slot::spine), nm.at("spine"));
  EXPECT_EQ(name_at(named, m, Slot::chest), nm.at("chest"));
  EXPECT_EQ(name_at(named, m, Slot::neck), nm.at("neck"));
  EXPECT_EQ(name_at(named, m, Slot::head), nm.at("head"));
  for (bool left : {true, false}) {
    auto slot = [&](Slot l) { return left ? l : mirror(l); };
    EXPECT_EQ(name_at(named, m, slot(Slot::leftShoulder)), sided(nm, "collar", left));
    EXPECT_EQ(name_at(named, m, slot(Slot::leftUpperArm)), sided(nm, "upper", left));
    EXPECT_EQ(name_at(named, m, slot(Slot::leftLowerArm)), sided(nm, "lower", left));
    EXPECT_EQ(name_at(named, m, slot(Slot::leftHand)), sided(nm, "hand", left));
    EXPECT_EQ(name_at(named, m, slot(Slot::leftUpperLeg)), sided(nm, "thigh", left));
    EXPECT_EQ(name_at(named, m, slot(Slot::leftLowerLeg)), sided(nm, "calf", left));
    EXPECT_EQ(name_at(named, m, slot(Slot::leftFoot)), sided(nm, "foot", left));
    EXPECT_EQ(name_at(named, m, slot(Slot::leftToes)), sided(nm, "toes", left));
    const char* keys[] = {"thumb", "index", "middle", "ring", "little"};
    for (int f = 0; f < 5; ++f)
      EXPECT_EQ(name_at(named, m, slot_at(index(left ? Slot::leftThumb : Slot::rightThumb) + f)), sided(nm, keys[f], left));
  }
}

// Both the rig and its names-erased copy.
void expect_body_named_and_not(const Skeleton& sk, const Names& nm) {
  {
    SCOPED_TRACE("named");
    expect_body(sk, classify(sk), nm);
  }
  SCOPED_TRACE("names erased");
  expect_body(sk, classify(test::with_meaningless_names(sk)), nm);
}

// Unreal-style names (the mannequin's), the thighs re-parented to the floor-level root.
const Names kUnreal = {
    {"root", "root"},         {"hips", "pelvis"},       {"spine", "spine_01"},    {"chest", "spine_03"},
    {"neck", "neck_01"},      {"head", "head"},         {"left", "l"},            {"right", "r"},
    {"thigh", "thigh_%"},     {"calf", "calf_%"},       {"foot", "foot_%"},       {"toes", "ball_%"},
    {"collar", "clavicle_%"}, {"upper", "upperarm_%"},  {"lower", "lowerarm_%"},  {"hand", "hand_%"},
    {"thumb", "thumb_01_%"},  {"index", "index_01_%"},  {"middle", "middle_01_%"}, {"ring", "ring_01_%"},
    {"little", "pinky_01_%"}, {"legs_on", "root"}};

// ---- 1. Legs that hang from a floor-level root beside the hips ---------------------------------

// A game rig (centimetres under a 0.01 Armature, Z up) whose root at the floor carries the pelvis
// and, as its siblings, the two thigh chains and the IK foot bones. The pelvis is still the hips:
// the bone the spine rises from, between the thighs.
TEST(ClassifierTorsoLegs, ThighsHangFromAFloorRootBesideThePelvis) {
  std::vector<Bone> v = body(kUnreal);
  v.push_back({"ik_foot_root", "root", {0.0f, 0.0f, 0.0f}});
  v.push_back({"ik_foot_l", "ik_foot_root", {0.09f, 0.08f, -0.02f}});
  v.push_back({"ik_foot_r", "ik_foot_root", {-0.09f, 0.08f, -0.02f}});
  Skeleton sk = in_armature(built(v), true);
  expect_body_named_and_not(sk, kUnreal);
}

// Blender names, the same shape in metres: Root -> Hips, Root -> Thigh.L / Thigh.R.
TEST(ClassifierTorsoLegs, BlenderRootCarriesHipsAndThighs) {
  const Names nm = {
      {"root", "Root"},          {"hips", "Hips"},          {"spine", "Spine"},        {"chest", "Chest"},
      {"neck", "Neck"},          {"head", "Head"},          {"left", "L"},             {"right", "R"},
      {"thigh", "Thigh.%"},      {"calf", "Shin.%"},        {"foot", "Foot.%"},        {"toes", "Toe.%"},
      {"collar", "Shoulder.%"},  {"upper", "UpperArm.%"},   {"lower", "LowerArm.%"},   {"hand", "Hand.%"},
      {"thumb", "Thumb1.%"},     {"index", "Index1.%"},     {"middle", "Middle1.%"},   {"ring", "Ring1.%"},
      {"little", "Little1.%"},   {"legs_on", "root"}};
  Skeleton sk = in_armature(built(body(nm)), false);
  expect_body_named_and_not(sk, nm);
}

// ---- 2. Real bones that carry no skin weight ---------------------------------------------------

const Names kBlenderRobot = {
    {"hips", "Hips"},         {"spine", "Abdomen"},      {"chest", "Torso"},       {"neck", "Neck"},
    {"head", "Head"},         {"left", "L"},             {"right", "R"},           {"thigh", "UpperLeg.%"},
    {"calf", "LowerLeg.%"},   {"foot", "Foot.%"},        {"toes", "Toe.%"},        {"collar", "Shoulder.%"},
    {"upper", "UpperArm.%"},  {"lower", "LowerArm.%"},   {"hand", "Palm.%"},       {"thumb", "Thumb1.%"},
    {"index", "Index1.%"},    {"middle", "Middle1.%"},   {"ring", "Ring1.%"},      {"little", "Little1.%"}};

// Every bone unweighted, a rigid mesh as the child of each: the leaves (head, toes, finger tips)
// are bones, not end markers.
TEST(ClassifierTorsoLegs, RigidMeshesParentedToUnweightedBones) {
  Skeleton sk = with_rigid_meshes(body(kBlenderRobot));
  expect_body_named_and_not(sk, kBlenderRobot);
}

// An IK game rig whose deform feet are re-parented to the floor-level root (to follow the foot
// controls) and carry no weight (low-poly bodies weight the foot to the shin): the shin ends at
// the ankle, the foot is a foot-named leaf under the root. Only its name tells it from an IK
// target, so there is no names-erased copy.
TEST(ClassifierTorsoLegs, UnweightedFootReparentedToTheRoot) {
  Names nm = kUnreal;
  nm["legs_on"] = "hips";
  std::vector<Bone> v = body(nm);
  for (auto& b : v)
    if (b.name == "foot_l" || b.name == "foot_r") b.parent = "root";
  std::vector<Bone> no_toes;
  for (const auto& b : v)
    if (b.name.rfind("ball_", 0) != 0) no_toes.push_back(b);
  Skeleton sk = in_armature(built(no_toes), true);
  for (const char* foot : {"foot_l", "foot_r"}) sk.nodes[node_named(sk, foot)].weighted = 0;
  HumanoidMap m = classify(sk);
  ASSERT_TRUE(m.humanoid) << m.reason;
  EXPECT_EQ(name_at(sk, m, Slot::hips), "pelvis");
  EXPECT_EQ(name_at(sk, m, Slot::leftLowerLeg), "calf_l");
  EXPECT_EQ(name_at(sk, m, Slot::leftFoot), "foot_l");
  EXPECT_EQ(name_at(sk, m, Slot::rightFoot), "foot_r");
}

// ---- 3. No names, the rest pose an animation frame with an arm above the head -----------------

// The left arm of `v` raised above the head, elbow bent (a waving frame saved as the rest pose,
// as Sketchfab downloads of animated scenes come); the fingers turn with the hand.
void raise_left_arm(std::vector<Bone>& v, const Names& nm) {
  const vec3 hand(0.24f, 1.97f, 0.04f);
  std::map<std::string, vec3> to = {{sided(nm, "upper", true), {0.15f, 1.45f, 0.0f}},
                                    {sided(nm, "lower", true), {0.22f, 1.71f, 0.02f}},
                                    {sided(nm, "hand", true), hand}};
  for (const char* f : {"thumb", "index", "middle", "ring", "little"})
    for (const std::string& name : {sided(nm, f, true), sided(nm, f, true) + "2"}) to[name] = vec3(0.0f);
  for (auto& b : v) {
    auto it = to.find(b.name);
    if (it == to.end()) continue;
    if (it->second != vec3(0.0f)) {
      b.world = it->second;
      continue;
    }
    const vec3 off = b.world - vec3(0.68f, 1.45f, 0.0f);  // from the T-pose hand: +X turned to +Y
    b.world = hand + vec3(0.1f * off.x - (off.y), off.x, off.z);
  }
}

TEST(ClassifierTorsoLegs, UnnamedArmRaisedAboveTheHead) {
  std::vector<Bone> v = body(kUnreal);
  raise_left_arm(v, kUnreal);
  Skeleton sk = in_armature(built(v), true);
  expect_body_named_and_not(sk, kUnreal);
}

// ---- 4. Stride rest poses, long legs under a short torso ---------------------------------------

// A running frame kept as the rest pose: the left foot planted ahead, the right kicked far
// behind (the knee bent back, the foot halfway up), as motion-capture exports often start.
TEST(ClassifierTorsoLegs, StrideWithOneFootKickedFarBehind) {
  std::vector<Bone> v = body(kBlenderRobot);
  const std::map<std::string, vec3> stride = {
      {"LowerLeg.L", {0.09f, 0.53f, 0.2f}},   {"Foot.L", {0.09f, 0.08f, 0.12f}},
      {"Toe.L", {0.09f, 0.01f, 0.25f}},       {"Toe.L_end", {0.09f, 0.01f, 0.33f}},
      {"LowerLeg.R", {-0.09f, 0.6f, -0.35f}}, {"Foot.R", {-0.09f, 0.45f, -0.75f}},
      {"Toe.R", {-0.09f, 0.4f, -0.85f}},      {"Toe.R_end", {-0.09f, 0.38f, -0.92f}}};
  for (auto& b : v)
    if (auto it = stride.find(b.name); it != stride.end()) b.world = it->second;
  Skeleton sk = built(v);
  expect_body_named_and_not(sk, kBlenderRobot);
}

// Stylised long legs under a short torso (fashion-illustration proportions): the hips at three
// quarters of the height, the spine and head rising less than half as far as the legs drop.
TEST(ClassifierTorsoLegs, LongLegsUnderAShortTorso) {
  std::vector<Bone> v = body(kUnreal);
  for (auto& b : v)
    b.world.y = b.world.y <= 1.0f ? b.world.y * 1.35f : 1.35f + (b.world.y - 1.0f) * 0.55f;
  Skeleton sk = in_armature(built(v), true);
  expect_body_named_and_not(sk, kUnreal);
}

// ---- 5. A numbered spine chain whose last bone is the head, beside a "forehead" ---------------

// Blender's default names along the spine (Bone, Bone.001, ...: the head is just the last), the
// limbs named, face bones on the head as Blender face rigs write them: the "Forehead" bones sit
// highest, but a forehead is not the head.
TEST(ClassifierTorsoLegs, NumberedSpineHeadBesideForeheadBones) {
  Names nm = kBlenderRobot;
  nm["hips"] = "Bone";
  nm["spine"] = "Bone.001";
  nm["chest"] = "Bone.002";
  nm["neck"] = "Bone.003";
  nm["head"] = "Bone.004";
  std::vector<Bone> v;
  for (const auto& b : body(nm))
    if (b.name != "Bone.004_end") v.push_back(b);
  v.push_back({"Forehead", "Bone.004", {0.0f, 1.74f, 0.09f}});
  v.push_back({"Forehead_L", "Bone.004", {0.04f, 1.73f, 0.08f}});
  v.push_back({"Forehead_R", "Bone.004", {-0.04f, 1.73f, 0.08f}});
  v.push_back({"Jaw", "Bone.004", {0.0f, 1.58f, 0.06f}});
  Skeleton sk = built(v);
  HumanoidMap m = classify(sk);
  expect_body(sk, m, nm);
}

// ---- 6. Three-segment (digitigrade) legs --------------------------------------------------------

// A mech or creature biped's leg as Blender writes it: thigh, shin (the knee forward), then a
// long metatarsus from a hock that bends backward ("Ankle", as zoology names that joint), the foot
// at the ground. LABELING.md: the shin is the lower leg, the metatarsus no slot, the foot the bone
// at the ground. `hip_bone` adds a short hip socket bone between the hips and each thigh.
std::vector<Bone> digitigrade_body(const Names& nm, bool hip_bone) {
  std::vector<Bone> v;
  for (auto b : body(nm)) {
    for (bool left : {true, false}) {
      const float s = left ? 1.0f : -1.0f;
      auto n = [&](const std::string& key) { return sided(nm, key, left); };
      if (b.name == n("thigh") && hip_bone) {
        v.push_back({n("hip"), b.parent, {s * 0.05f, 0.98f, 0.0f}});
        b.parent = n("hip");
      }
      if (b.name == n("calf")) b.world = {s * 0.09f, 0.62f, 0.1f};
      if (b.name == n("foot")) b.world = {s * 0.09f, 0.05f, -0.03f}, b.parent = n("hock");
    }
    v.push_back(b);
    for (bool left : {true, false})
      if (b.name == sided(nm, "calf", left))
        v.push_back({sided(nm, "hock", left), b.name, {(left ? 1.0f : -1.0f) * 0.09f, 0.35f, -0.14f}});
  }
  return v;
}

const Names kMech = {
    {"hips", "Pelvis"},       {"spine", "Spine"},        {"chest", "Chest"},       {"neck", "Neck"},
    {"head", "Head"},         {"left", "L"},             {"right", "R"},           {"hip", "Hip.%"},
    {"thigh", "Thigh.%"},     {"calf", "Shin.%"},        {"hock", "Ankle.%"},      {"foot", "Foot.%"},
    {"toes", "Toe.%"},        {"collar", "Shoulder.%"},  {"upper", "UpperArm.%"},  {"lower", "Forearm.%"},
    {"hand", "Hand.%"},       {"thumb", "Thumb1.%"},     {"index", "Index1.%"},    {"middle", "Middle1.%"},
    {"ring", "Ring1.%"},      {"little", "Little1.%"}};

TEST(ClassifierTorsoLegs, DigitigradeLegsThighShinHockFoot) {
  expect_body_named_and_not(built(digitigrade_body(kMech, false)), kMech);
}

// The same leg below a short hip socket bone, without toes: the thigh is the first long bone.
TEST(ClassifierTorsoLegs, DigitigradeLegsBelowAHipBoneWithoutToes) {
  std::vector<Bone> v;
  for (const auto& b : digitigrade_body(kMech, true))
    if (b.name.rfind("Toe.", 0) != 0) v.push_back(b);
  const Skeleton sk = built(v);
  for (const Skeleton& s : {sk, test::with_meaningless_names(sk)}) {
    const HumanoidMap m = classify(s);
    ASSERT_TRUE(m.humanoid) << m.reason;
    for (bool left : {true, false}) {
      auto slot = [&](Slot l) { return left ? l : mirror(l); };
      EXPECT_EQ(name_at(sk, m, slot(Slot::leftUpperLeg)), sided(kMech, "thigh", left));
      EXPECT_EQ(name_at(sk, m, slot(Slot::leftLowerLeg)), sided(kMech, "calf", left));
      EXPECT_EQ(name_at(sk, m, slot(Slot::leftFoot)), sided(kMech, "foot", left));
      EXPECT_FALSE(m.has(slot(Slot::leftToes)));
    }
  }
}

// Short part words read only where a word starts; the compounds the corpus uses still match.
TEST(ClassifierTorsoLegs, ShortPartWordsStartAWord) {
  EXPECT_NE(analyze_bone_name("Forehead").part, BonePart::head);
  EXPECT_NE(analyze_bone_name("Forehead_L").part, BonePart::head);
  EXPECT_EQ(analyze_bone_name("mixamorig:HeadTop_End").part, BonePart::head);
  EXPECT_EQ(analyze_bone_name("head_Armature").part, BonePart::head);
  EXPECT_EQ(analyze_bone_name("upper_arm.l_Armature").part, BonePart::upper_arm);
  EXPECT_EQ(analyze_bone_name("mixamorig:LeftUpLeg").part, BonePart::thigh);
  EXPECT_EQ(analyze_bone_name("LeftToeBase").part, BonePart::toes);
}

}  // namespace
}  // namespace embody
