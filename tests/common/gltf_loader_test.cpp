#include <embody/avatar/gltf_loader.hpp>

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_paths.hpp"

namespace embody {
namespace {

namespace fs = std::filesystem;

std::vector<uint8_t> read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

// The error text of loading `bytes`, or "" when it loaded.
std::string load_error(const std::vector<uint8_t>& bytes, const std::string& name = "damaged.glb",
                       const std::string& base_dir = "") {
  try {
    load_skeleton_from_memory(bytes, name, base_dir);
  } catch (const AvatarLoadError& e) {
    return e.what();
  }
  return "";
}

class CorpusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    corpus_ = test::corpus_dir();
    if (!corpus_) GTEST_SKIP() << test::corpus_missing_message();
  }
  fs::path avatar(const std::string& name) const { return *corpus_ / "avatars" / name; }
  std::optional<fs::path> corpus_;
};

TEST_F(CorpusTest, EveryCorpusAvatarLoads) {
  auto files = test::avatar_files(*corpus_ / "avatars");
  ASSERT_GE(files.size(), 36u);
  for (const auto& f : files) {
    SCOPED_TRACE(f.string());
    Skeleton sk;
    ASSERT_NO_THROW(sk = load_skeleton(f.string()));
    EXPECT_GT(sk.nodes.size(), 10u);
    EXPECT_FALSE(sk.roots.empty());
    EXPECT_GT(sk.height, 0.0f);
    for (const auto& n : sk.nodes) EXPECT_TRUE(is_finite(n.world_position()));
  }
}

TEST_F(CorpusTest, KeepsTreeJointsAndHeight) {
  Skeleton sk = load_skeleton(avatar("mixamo_xbot_runxaway.glb").string());
  ASSERT_EQ(sk.nodes.size(), 68u);
  EXPECT_EQ(sk.joint_count(), 65u);
  EXPECT_EQ(sk.nodes[64].name, "mixamorig:Hips");  // node indices are the file's own
  EXPECT_TRUE(sk.nodes[64].is_joint);
  EXPECT_EQ(sk.nodes[1].name, "mixamorig:Head");
  EXPECT_TRUE(sk.is_ancestor(64, 1));
  // X Bot stands about 1.8 m tall; the head joint sits about 1.6 m up, in metres after the Armature's 0.01.
  EXPECT_NEAR(sk.height, 1.81f, 0.02f);
  EXPECT_NEAR(sk.nodes[1].world_position().y, 1.6f, 0.1f);
}

TEST_F(CorpusTest, ZUpWrapperIsApplied) {
  // COLLADA2GLTF puts a Z-up to Y-up matrix above the rig: the head must end up high in +Y.
  Skeleton sk = load_skeleton(avatar("collada_riggedfigure_named_raylib.glb").string());
  EXPECT_NEAR(sk.height, 1.45f, 0.05f);
  float top = -1e9f;
  for (const auto& n : sk.nodes)
    if (n.is_joint) top = std::max(top, n.world_position().y);
  EXPECT_GT(top, 1.0f);
}

TEST_F(CorpusTest, VrmHumanoidIsKept) {
  Skeleton v0 = load_skeleton(avatar("godette.vrm").string());
  ASSERT_TRUE(v0.vrm.has_value());
  EXPECT_EQ(v0.vrm->version, 0);
  EXPECT_TRUE(v0.vrm->bones.count("hips"));
  Skeleton v1 = load_skeleton(avatar("vrmaddon_example.vrm").string());
  ASSERT_TRUE(v1.vrm.has_value());
  EXPECT_EQ(v1.vrm->version, 1);
  EXPECT_TRUE(v1.vrm->bones.count("leftHand"));
}

TEST_F(CorpusTest, SkinlessVrmLoads) {
  Skeleton sk = load_skeleton(avatar("vrmspec_mtoon_uvanim.vrm").string());
  EXPECT_EQ(sk.skins.size(), 0u);
  ASSERT_TRUE(sk.vrm.has_value());
  EXPECT_GT(sk.vrm->bones.size(), 15u);
}

TEST_F(CorpusTest, DracoCompressedMeshLoads) {
  Skeleton sk = load_skeleton(avatar("mixamo_soldier_demiGodf9.glb").string());
  EXPECT_EQ(sk.joint_count(), 65u);
  EXPECT_GT(sk.height, 1.5f);
}

TEST_F(CorpusTest, MarksUnweightedJoints) {
  // Mixamo end bones (HeadTop_End) carry no skin weight; the head does.
  Skeleton sk = load_skeleton(avatar("mixamo_xbot_runxaway.glb").string());
  int head_top = -1;
  for (size_t i = 0; i < sk.nodes.size(); ++i)
    if (sk.nodes[i].name == "mixamorig:HeadTop_End") head_top = static_cast<int>(i);
  ASSERT_GE(head_top, 0);
  EXPECT_EQ(sk.nodes[head_top].weighted, 0);
  EXPECT_EQ(sk.nodes[1].weighted, 1);
}

TEST_F(CorpusTest, GltfWithSeparateBinCountsBothFiles) {
  auto path = avatar("Superhero_Male_FullBody.gltf");
  Skeleton sk = load_skeleton(path.string());
  EXPECT_EQ(sk.size_bytes, fs::file_size(path) + fs::file_size(avatar("Superhero_Male_FullBody.bin")));
}

TEST_F(CorpusTest, MissingImagesStillLoad) {
  // The Sketchfab exports reference textures that the corpus does not ship.
  Skeleton sk = load_skeleton(avatar("vrspace_boris/scene.gltf").string());
  EXPECT_GT(sk.joint_count(), 50u);
}

// Damaged files: each is a copy of a corpus file broken in one way; the key part of each message
// is asserted word for word.
class DamagedFileTest : public CorpusTest {};

TEST_F(DamagedFileTest, NotGltf) {
  std::string text = "hello, I am not a model";
  EXPECT_EQ(load_error(std::vector<uint8_t>(text.begin(), text.end()), "x.glb"),
            "x.glb: not a glTF file (neither GLB magic nor a JSON object)");
}

TEST_F(DamagedFileTest, EmptyFile) { EXPECT_EQ(load_error({}, "x.glb"), "x.glb: empty file"); }

TEST_F(DamagedFileTest, TruncatedGlb) {
  auto bytes = read_file(avatar("kaykit_knight.glb"));
  const size_t full = bytes.size();
  bytes.resize(full / 2);
  EXPECT_EQ(load_error(bytes), "damaged.glb: truncated GLB: the header says " + std::to_string(full) +
                                   " bytes, the file has " + std::to_string(full / 2));
  bytes.resize(7);
  EXPECT_EQ(load_error(bytes), "damaged.glb: truncated GLB: 7 bytes, the header alone needs 12");
}

TEST_F(DamagedFileTest, MissingBuffer) {
  // A .gltf whose .bin is not beside it.
  auto bytes = read_file(avatar("vrspace_troll/scene.gltf"));
  auto dir = fs::temp_directory_path() / "embody_missing_bin";
  fs::create_directories(dir);
  std::string err = load_error(bytes, "scene.gltf", dir.string());
  EXPECT_EQ(err.rfind("scene.gltf: missing buffer: ", 0), 0u) << err;
  EXPECT_NE(err.find("scene.bin"), std::string::npos) << err;
}

TEST_F(DamagedFileTest, ShortBuffer) {
  // The .bin is there but cut short: the buffer no longer holds what its bufferViews say.
  auto dir = fs::temp_directory_path() / "embody_short_bin";
  fs::create_directories(dir);
  fs::copy_file(avatar("vrspace_troll/scene.gltf"), dir / "scene.gltf", fs::copy_options::overwrite_existing);
  auto bin = read_file(avatar("vrspace_troll/scene.bin"));
  bin.resize(bin.size() / 3);
  std::ofstream(dir / "scene.bin", std::ios::binary).write(reinterpret_cast<const char*>(bin.data()), bin.size());
  std::string err;
  try {
    load_skeleton((dir / "scene.gltf").string());
  } catch (const AvatarLoadError& e) {
    err = e.what();
  }
  EXPECT_NE(err.find((dir / "scene.gltf").string() + ": "), std::string::npos) << err;
  EXPECT_NE(err.find(": short buffer: "), std::string::npos) << err;
}

// Edits the JSON of a .gltf corpus file and loads it beside its original .bin.
std::string load_error_after_edit(const fs::path& gltf, const std::function<void(nlohmann::json&)>& edit) {
  auto bytes = read_file(gltf);
  auto j = nlohmann::json::parse(bytes.begin(), bytes.end());
  edit(j);
  std::string text = j.dump();
  return load_error(std::vector<uint8_t>(text.begin(), text.end()), "edited.gltf", gltf.parent_path().string());
}

TEST_F(DamagedFileTest, AccessorOutOfRange) {
  auto path = avatar("vrspace_troll/scene.gltf");
  int ibm = -1, view = -1;
  size_t view_length = 0;
  std::string err = load_error_after_edit(path, [&](nlohmann::json& j) {
    ibm = j["skins"][0]["inverseBindMatrices"];
    view = j["accessors"][ibm]["bufferView"];
    view_length = j["bufferViews"][view]["byteLength"];
    j["accessors"][ibm]["count"] = static_cast<int>(j["accessors"][ibm]["count"]) * 4;
  });
  EXPECT_EQ(err.substr(0, err.find(" (needs")),
            "edited.gltf: accessors[" + std::to_string(ibm) + "] runs past the end of bufferViews[" +
                std::to_string(view) + "]");
  EXPECT_NE(err.find("has " + std::to_string(view_length) + ")"), std::string::npos) << err;
}

TEST_F(DamagedFileTest, JointOutOfRange) {
  std::string err = load_error_after_edit(avatar("vrspace_troll/scene.gltf"), [](nlohmann::json& j) {
    j["skins"][0]["joints"][5] = 9999;
  });
  EXPECT_EQ(err, "edited.gltf: skins[0].joints[5] out of range (nodes[9999])");
}

TEST_F(DamagedFileTest, CycleInNodeTree) {
  int hips = -1;
  std::string err = load_error_after_edit(avatar("vrspace_troll/scene.gltf"), [&](nlohmann::json& j) {
    // Make the first root a child of one of its own descendants: a loop with no way back to a scene.
    int root = j["scenes"][0]["nodes"][0];
    int child = j["nodes"][root]["children"][0];
    j["nodes"][child]["children"].push_back(root);
    hips = root;
  });
  EXPECT_NE(err.find("edited.gltf: cycle in the node tree"), std::string::npos) << err;
}

TEST_F(DamagedFileTest, NonFiniteTransform) {
  // JSON has no NaN literal; a number too large for the 32-bit floats the server computes in
  // (an exporter's overflow) would become infinity and must be refused with the exact place named.
  auto path = avatar("vrspace_troll/scene.gltf");
  auto bytes = read_file(path);
  auto j = nlohmann::json::parse(bytes.begin(), bytes.end());
  int target = -1;
  for (size_t i = 0; i < j["nodes"].size() && target < 0; ++i)
    if (j["nodes"][i].contains("translation")) target = static_cast<int>(i);
  ASSERT_GE(target, 0);
  j["nodes"][target]["translation"][1] = 12345.678;
  std::string edited = j.dump();
  auto m = edited.find("12345.678");
  ASSERT_NE(m, std::string::npos);
  edited.replace(m, 9, "1e300");
  EXPECT_EQ(load_error(std::vector<uint8_t>(edited.begin(), edited.end()), "edited.gltf", path.parent_path().string()),
            "edited.gltf: nodes[" + std::to_string(target) + "].translation[1] is not finite");
}

TEST_F(DamagedFileTest, OverSizeLimit) {
  auto path = avatar("kaykit_knight.glb");
  LoadOptions options;
  options.max_bytes = 1000;
  try {
    load_skeleton(path.string(), options);
    FAIL() << "loaded a file over the limit";
  } catch (const AvatarLoadError& e) {
    EXPECT_EQ(std::string(e.what()), path.string() + ": file is " + std::to_string(fs::file_size(path)) +
                                         " bytes, over the limit of 1000");
  }
}

TEST(LoaderTest, NoSuchFile) {
  try {
    load_skeleton("/nonexistent/x.glb");
    FAIL();
  } catch (const AvatarLoadError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/x.glb: no such file");
  }
}

}  // namespace
}  // namespace embody
