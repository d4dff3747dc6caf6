// The avatars the project ships (assets/avatars/): the mannequins generate_avatars.py writes load,
// have the rig they are meant to have, their labels (tests/data/avatar_labels/) name real joints,
// and the generator still reproduces the committed files byte for byte; the bundled CC0
// characters are humanoids with their materials and textures, one of them the default.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include <unistd.h>

#include <embody/avatar/gltf_loader.hpp>
#include <embody/recognize/classifier.hpp>
#include "test_paths.hpp"

namespace embody {
namespace {

namespace fs = std::filesystem;

struct Expected {
  std::string stem;
  size_t joints;       // every bone, end bones included
  float height;        // metres
  std::string left_hand, right_hand, hips, head;
};

// What generate_avatars.py means to make.
const std::vector<Expected>& expected_avatars() {
  static const std::vector<Expected> v = {
      {"embody_mixamo_t", 65, 1.75f, "mixamorig:LeftHand", "mixamorig:RightHand", "mixamorig:Hips", "mixamorig:Head"},
      {"embody_blender_a", 64, 1.65f, "hand.L", "hand.R", "pelvis", "head"},
      {"embody_compact_zup", 51, 1.58f, "hand.l", "hand.r", "hips", "head"},
  };
  return v;
}

// The CC0 characters copied in unchanged (LICENSE.md says from where).
const std::vector<std::string>& bundled_characters() {
  static const std::vector<std::string> v = {"kaykit_knight", "quaternius_adventurer"};
  return v;
}

std::vector<std::string> generated_stems() {
  std::vector<std::string> out;
  for (const auto& e : expected_avatars()) out.push_back(e.stem);
  std::sort(out.begin(), out.end());
  return out;
}

fs::path avatars_dir() { return test::source_dir() / "assets" / "avatars"; }
fs::path labels_dir() { return test::source_dir() / "tests" / "data" / "avatar_labels"; }

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

int find_node(const Skeleton& sk, const std::string& name) {
  for (size_t i = 0; i < sk.nodes.size(); ++i)
    if (sk.nodes[i].name == name) return static_cast<int>(i);
  return -1;
}

std::vector<std::string> glb_stems(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".glb") out.push_back(e.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(DefaultAvatars, EveryShippedFileIsExpected) {
  auto stems = glb_stems(avatars_dir());
  std::vector<std::string> want = generated_stems();
  want.insert(want.end(), bundled_characters().begin(), bundled_characters().end());
  std::sort(want.begin(), want.end());
  EXPECT_EQ(stems, want);
  for (const auto& s : generated_stems()) {
    SCOPED_TRACE(s);
    EXPECT_LT(fs::file_size(avatars_dir() / (s + ".glb")), 300u * 1024u);
    EXPECT_TRUE(fs::exists(labels_dir() / (s + ".json")));
  }
  const std::string license = read_text(avatars_dir() / "LICENSE.md");
  for (const auto& s : bundled_characters()) {
    SCOPED_TRACE(s);
    EXPECT_LT(fs::file_size(avatars_dir() / (s + ".glb")), 2u * 1024u * 1024u);  // the image carries them
    EXPECT_NE(license.find("`" + s + ".glb`"), std::string::npos) << "LICENSE.md must say where it came from";
  }
  EXPECT_TRUE(fs::exists(avatars_dir() / "generate_avatars.py"));
  // The catalog metadata the server reads: a display name and the licence of every avatar, and
  // exactly one default, a character that looks like a person (not a mannequin).
  const auto meta = nlohmann::json::parse(read_text(avatars_dir() / "avatars.json"));
  ASSERT_TRUE(meta.is_object());
  EXPECT_EQ(meta.size(), stems.size());
  std::vector<std::string> defaults;
  for (const auto& s : stems) {
    SCOPED_TRACE(s);
    ASSERT_TRUE(meta.contains(s));
    EXPECT_EQ(meta[s].value("license", ""), "CC0-1.0");
    EXPECT_FALSE(meta[s].value("name", "").empty());
    if (meta[s].value("default", false)) defaults.push_back(s);
    // The mannequins are marked so that clients offer people the characters first.
    const bool character = std::find(bundled_characters().begin(), bundled_characters().end(), s) != bundled_characters().end();
    EXPECT_EQ(meta[s].value("mannequin", false), !character);
  }
  ASSERT_EQ(defaults.size(), 1u);
  EXPECT_NE(std::find(bundled_characters().begin(), bundled_characters().end(), defaults[0]), bundled_characters().end());
}

TEST(DefaultAvatars, BundledCharactersAreHumanoidsWithTheirLooks) {
  for (const auto& s : bundled_characters()) {
    SCOPED_TRACE(s);
    Skeleton sk;
    ASSERT_NO_THROW(sk = load_skeleton((avatars_dir() / (s + ".glb")).string()));
    const HumanoidMap m = classify(sk);
    EXPECT_TRUE(m.humanoid) << (m.not_found.empty() ? "" : m.not_found.front());
    for (Slot slot : {Slot::hips, Slot::head, Slot::leftHand, Slot::rightHand, Slot::leftFoot, Slot::rightFoot})
      EXPECT_TRUE(m.has(slot)) << slot_name(slot);
    EXPECT_GT(sk.height, 0.5f);
  }
  // Their looks came with them: the knight's texture, the adventurer's coloured materials.
  auto json_chunk = [](const std::string& glb) {
    uint32_t n = 0;
    std::memcpy(&n, glb.data() + 12, 4);
    return nlohmann::json::parse(glb.substr(20, n));
  };
  const auto knight = json_chunk(read_text(avatars_dir() / "kaykit_knight.glb"));
  EXPECT_GE(knight["images"].size(), 1u);
  const auto adventurer = json_chunk(read_text(avatars_dir() / "quaternius_adventurer.glb"));
  EXPECT_GE(adventurer["materials"].size(), 5u);
}

TEST(DefaultAvatars, LoadWithTheirRig) {
  for (const auto& e : expected_avatars()) {
    SCOPED_TRACE(e.stem);
    Skeleton sk;
    ASSERT_NO_THROW(sk = load_skeleton((avatars_dir() / (e.stem + ".glb")).string()));
    EXPECT_TRUE(sk.warnings.empty());
    ASSERT_EQ(sk.skins.size(), 1u);
    EXPECT_EQ(sk.joint_count(), e.joints);
    EXPECT_EQ(sk.skins[0].joints.size(), e.joints);
    EXPECT_NEAR(sk.height, e.height, 0.05f);
    EXPECT_NEAR(sk.bounds.min.y, 0.0f, 0.01f);  // standing on the ground
    for (const auto& n : sk.nodes) EXPECT_TRUE(is_finite(n.world_position())) << n.name;

    const int lh = find_node(sk, e.left_hand), rh = find_node(sk, e.right_hand);
    const int hips = find_node(sk, e.hips), head = find_node(sk, e.head);
    ASSERT_GE(lh, 0);
    ASSERT_GE(rh, 0);
    ASSERT_GE(hips, 0);
    ASSERT_GE(head, 0);
    // Y up, facing +Z: the avatar's own left is +X.
    EXPECT_GT(sk.nodes[lh].world_position().x, 0.3f);
    EXPECT_LT(sk.nodes[rh].world_position().x, -0.3f);
    EXPECT_GT(sk.nodes[head].world_position().y, 0.8f * e.height);
    EXPECT_GT(sk.nodes[head].world_position().y, sk.nodes[hips].world_position().y + 0.4f);
    // Every bone but the end bones carries weight; end bones carry none.
    for (int j : sk.skins[0].joints) {
      const auto& n = sk.nodes[j];
      EXPECT_EQ(n.weighted, n.children.empty() ? 0 : 1) << n.name;
    }
  }
}

TEST(DefaultAvatars, RigConventionsDiffer) {
  // Mixamo: metres, identity rest rotations, hips a scene root.
  Skeleton mixamo = load_skeleton((avatars_dir() / "embody_mixamo_t.glb").string());
  const int mh = find_node(mixamo, "mixamorig:Hips");
  ASSERT_GE(mh, 0);
  EXPECT_EQ(mixamo.nodes[mh].parent, -1);
  EXPECT_NEAR(mixamo.nodes[mh].rest.translation.y, 0.96f, 1e-4f);
  for (const auto& n : mixamo.nodes) EXPECT_NEAR(std::abs(n.rest.rotation.w), 1.0f, 1e-6f) << n.name;
  // T-pose: the hand as high as the shoulder.
  const auto lh = mixamo.nodes[find_node(mixamo, "mixamorig:LeftHand")].world_position();
  const auto la = mixamo.nodes[find_node(mixamo, "mixamorig:LeftArm")].world_position();
  EXPECT_NEAR(lh.y, la.y, 0.01f);

  // Blender: centimetres under Armature (scale 0.01), bone rolls, A-pose.
  Skeleton blender = load_skeleton((avatars_dir() / "embody_blender_a.glb").string());
  const int armature = find_node(blender, "Armature");
  const int pelvis = find_node(blender, "pelvis");
  ASSERT_GE(armature, 0);
  ASSERT_GE(pelvis, 0);
  EXPECT_EQ(blender.nodes[pelvis].parent, armature);
  EXPECT_NEAR(blender.nodes[armature].rest.scale.x, 0.01f, 1e-6f);
  EXPECT_GT(blender.nodes[pelvis].rest.translation.y, 80.0f);         // centimetres
  EXPECT_NEAR(blender.nodes[pelvis].world_position().y, 0.905f, 0.01f);  // metres in the world
  int rotated = 0;
  for (int j : blender.skins[0].joints) {
    const auto& n = blender.nodes[j];
    rotated += std::abs(n.rest.rotation.w) < 0.999f;
    if (n.children.size() != 1) continue;
    // Blender bone roll: the bone's own +Y runs along the bone, toward its only child.
    const vec3 along = glm::normalize(blender.nodes[n.children[0]].world_position() - n.world_position());
    EXPECT_GT(glm::dot(along, glm::normalize(vec3(n.rest_world[1]))), 0.999f) << n.name;
  }
  EXPECT_GE(rotated, 35);
  const auto bh = blender.nodes[find_node(blender, "hand.L")].world_position();
  const auto ba = blender.nodes[find_node(blender, "upper_arm.L")].world_position();
  EXPECT_NEAR(std::atan2(ba.y - bh.y, bh.x - ba.x), 0.785f, 0.05f);  // 45 degrees down

  // Compact: no neck and no clavicles, under a Root rotated -90 degrees about X (authored Z-up).
  Skeleton compact = load_skeleton((avatars_dir() / "embody_compact_zup.glb").string());
  const int root = find_node(compact, "Root");
  const int chest = find_node(compact, "chest");
  ASSERT_GE(root, 0);
  ASSERT_GE(chest, 0);
  EXPECT_NEAR(compact.nodes[root].rest.rotation.x, -0.7071068f, 1e-5f);
  EXPECT_EQ(compact.nodes[find_node(compact, "head")].parent, chest);
  EXPECT_EQ(compact.nodes[find_node(compact, "upperarm.l")].parent, chest);
  EXPECT_GT(compact.nodes[find_node(compact, "hips")].rest.translation.z, 0.8f);  // up is +Z inside Root
}

TEST(DefaultAvatars, LabelsNameExistingJoints) {
  const std::vector<std::string> required = {"hips",         "spine",         "chest",        "head",
                                             "leftUpperArm", "leftLowerArm",  "leftHand",     "rightUpperArm",
                                             "rightLowerArm", "rightHand",    "leftUpperLeg", "leftLowerLeg",
                                             "leftFoot",     "leftToes",      "rightUpperLeg", "rightLowerLeg",
                                             "rightFoot",    "rightToes",     "leftThumb",    "leftIndex",
                                             "leftMiddle",   "leftRing",      "leftLittle",   "rightThumb",
                                             "rightIndex",   "rightMiddle",   "rightRing",    "rightLittle"};
  for (const auto& e : expected_avatars()) {
    SCOPED_TRACE(e.stem);
    Skeleton sk = load_skeleton((avatars_dir() / (e.stem + ".glb")).string());
    const auto label = nlohmann::json::parse(read_text(labels_dir() / (e.stem + ".json")));
    EXPECT_EQ(label.at("file"), e.stem + ".glb");
    EXPECT_EQ(label.at("humanoid"), true);
    EXPECT_EQ(label.at("up"), "+Y");
    EXPECT_EQ(label.at("forward"), "+Z");
    EXPECT_EQ(label.at("names_mirrored"), false);
    EXPECT_TRUE(label.at("uncertain").empty());
    const auto& bones = label.at("bones");
    const auto& index = label.at("node_index");
    EXPECT_EQ(bones.size(), index.size());
    for (const auto& slot : required) EXPECT_TRUE(index.contains(slot)) << slot;
    EXPECT_EQ(bones.at("leftHand"), e.left_hand);
    EXPECT_EQ(bones.at("hips"), e.hips);
    std::set<int> used;
    for (const auto& [slot, value] : index.items()) {
      SCOPED_TRACE(slot);
      const int i = value.get<int>();
      ASSERT_GE(i, 0);
      ASSERT_LT(i, static_cast<int>(sk.nodes.size()));
      const auto& n = sk.nodes[i];
      EXPECT_TRUE(n.is_joint);
      EXPECT_EQ(n.weighted, 1);
      EXPECT_EQ(n.name, bones.at(slot).get<std::string>());
      EXPECT_TRUE(used.insert(i).second) << "two slots on one node";
      // Sides are anatomical: left slots at +X, right slots at -X.
      if (slot.rfind("left", 0) == 0) {
        EXPECT_GT(n.world_position().x, 0.01f);
      }
      if (slot.rfind("right", 0) == 0) {
        EXPECT_LT(n.world_position().x, -0.01f);
      }
    }
    // Chain order: each slot of a limb lies below the one before it.
    for (const char* side : {"left", "right"}) {
      const std::string s = side;
      for (const auto& chain : std::vector<std::vector<std::string>>{
               {"hips", s + "UpperLeg", s + "LowerLeg", s + "Foot", s + "Toes"},
               {"chest", s + "UpperArm", s + "LowerArm", s + "Hand", s + "Index"}})
        for (size_t k = 1; k < chain.size(); ++k)
          EXPECT_TRUE(sk.is_ancestor(index.at(chain[k - 1]).get<int>(), index.at(chain[k]).get<int>()))
              << chain[k - 1] << " above " << chain[k];
    }
    EXPECT_TRUE(sk.is_ancestor(index.at("hips").get<int>(), index.at("head").get<int>()));
  }
}

TEST(DefaultAvatars, GeneratorReproducesCommittedFiles) {
  if (std::system("python3 -c pass > /dev/null 2>&1") != 0) GTEST_SKIP() << "python3 not found";
  const fs::path out = fs::temp_directory_path() / ("embody_default_avatars_" + std::to_string(::getpid()));
  fs::remove_all(out);
  fs::create_directories(out);
  const fs::path script = avatars_dir() / "generate_avatars.py";
  const std::string cmd = "python3 '" + script.string() + "' --out '" + out.string() + "' --labels '" +
                          (out / "labels").string() + "' > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  EXPECT_EQ(glb_stems(out), generated_stems());
  for (const auto& stem : generated_stems()) {
    SCOPED_TRACE(stem);
    EXPECT_TRUE(read_text(out / (stem + ".glb")) == read_text(avatars_dir() / (stem + ".glb")))
        << "assets/avatars/" << stem << ".glb differs from what generate_avatars.py writes: regenerate and commit";
    EXPECT_EQ(read_text(out / "labels" / (stem + ".json")), read_text(labels_dir() / (stem + ".json")));
  }
  EXPECT_EQ(read_text(out / "avatars.json"), read_text(avatars_dir() / "avatars.json"));
  fs::remove_all(out);
}

}  // namespace
}  // namespace embody
