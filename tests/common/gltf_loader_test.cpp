#include <embody/avatar/gltf_loader.hpp>

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <functional>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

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

// An upload's bounds on the work after parsing: more nodes, accessors or meshes than allowed.
TEST_F(DamagedFileTest, OverNodeAccessorOrMeshLimit) {
  auto path = avatar("kaykit_knight.glb");
  auto refused = [&](LoadOptions options) {
    try {
      load_skeleton(path.string(), options);
      return std::string("loaded");
    } catch (const AvatarLoadError& e) {
      return std::string(e.what());
    }
  };
  LoadOptions o;
  o.max_nodes = 5;
  EXPECT_NE(refused(o).find("nodes, over the limit of 5"), std::string::npos) << refused(o);
  o = {};
  o.max_accessors = 3;
  EXPECT_NE(refused(o).find("accessors, over the limit of 3"), std::string::npos) << refused(o);
  o = {};
  o.max_meshes = 0;
  o.max_nodes = 100000;
  EXPECT_EQ(refused(o), "loaded");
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

// Files built in memory, each written the way a real tool writes it: a three-joint rig
// (Armature > Hips > Spine > Head) skinning one four-vertex mesh that hangs beside the Armature.
using nlohmann::json;

constexpr int kFloat = 5126, kUnsignedByte = 5121, kUnsignedShort = 5123;

template <class T>
void append(std::vector<uint8_t>& bin, std::initializer_list<T> values) {
  for (T v : values) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bin.insert(bin.end(), p, p + sizeof v);
  }
}

// A GLB as exporters write it: the JSON chunk padded with spaces, the BIN chunk with zeros.
std::vector<uint8_t> make_glb(const json& j, std::vector<uint8_t> bin) {
  std::string text = j.dump();
  while (text.size() % 4) text.push_back(' ');
  while (bin.size() % 4) bin.push_back(0);
  std::vector<uint8_t> out;
  auto u32 = [&](uint32_t v) { append<uint32_t>(out, {v}); };
  out.insert(out.end(), {'g', 'l', 'T', 'F'});
  u32(2);
  u32(static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
  u32(static_cast<uint32_t>(text.size()));
  out.insert(out.end(), {'J', 'S', 'O', 'N'});
  out.insert(out.end(), text.begin(), text.end());
  u32(static_cast<uint32_t>(bin.size()));
  out.insert(out.end(), {'B', 'I', 'N', 0});
  out.insert(out.end(), bin.begin(), bin.end());
  return out;
}

// The rig's JSON without buffers, bufferViews and accessors; the tests lay those out. Accessors:
// 0 inverse bind matrices, 1 POSITION, 2 JOINTS_0, 3 WEIGHTS_0.
json rig_json() {
  return json::parse(R"({
    "asset": {"version": "2.0"},
    "scene": 0, "scenes": [{"nodes": [0, 4]}],
    "nodes": [
      {"name": "Armature", "children": [1]},
      {"name": "Hips", "translation": [0, 1, 0], "children": [2]},
      {"name": "Spine", "translation": [0, 0.5, 0], "children": [3]},
      {"name": "Head", "translation": [0, 0.5, 0]},
      {"name": "Body", "mesh": 0, "skin": 0}],
    "skins": [{"joints": [1, 2, 3], "inverseBindMatrices": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 1, "JOINTS_0": 2, "WEIGHTS_0": 3}}]}]
  })");
}

// The inverse of each joint's rest world (a translation to y = 1, 1.5, 2), column-major.
std::vector<uint8_t> rig_inverse_binds() {
  std::vector<uint8_t> bin;
  for (float y : {1.0f, 1.5f, 2.0f})
    append<float>(bin, {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -y, 0, 1});
  return bin;
}

json rig_accessors(int ibm_view, int pos_view, int joints_view, int weights_view) {
  return json::array(
      {{{"bufferView", ibm_view}, {"componentType", kFloat}, {"count", 3}, {"type", "MAT4"}},
       {{"bufferView", pos_view},
        {"componentType", kFloat},
        {"count", 4},
        {"type", "VEC3"},
        {"min", {-0.3, 0.9, -0.1}},
        {"max", {0.3, 1.8, 0.1}}},
       {{"bufferView", joints_view},
        {"componentType", kUnsignedByte},
        {"count", 4},
        {"type", "VEC4"}},
       {{"bufferView", weights_view}, {"componentType", kFloat}, {"count", 4}, {"type", "VEC4"}}});
}

// POSITION (48 bytes), JOINTS_0 (16), WEIGHTS_0 (64): Hips and Spine carry weight, Head none.
std::vector<uint8_t> rig_positions() {
  std::vector<uint8_t> bin;
  append<float>(bin, {-0.3f, 0.9f, -0.1f, 0.3f, 0.9f, 0.1f, 0.0f, 1.6f, 0.0f, 0.0f, 1.8f, 0.1f});
  return bin;
}
std::vector<uint8_t> rig_joints() { return {0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0}; }
std::vector<uint8_t> rig_weights() {
  std::vector<uint8_t> bin;
  append<float>(bin, {1, 0, 0, 0, 1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 1, 0, 0, 0});
  return bin;
}

void expect_rig_skin(const Skeleton& sk) {
  ASSERT_EQ(sk.skins.size(), 1u);
  EXPECT_EQ(sk.skins[0].joints, (std::vector<int>{1, 2, 3}));
  ASSERT_EQ(sk.skins[0].inverse_binds.size(), 3u);
  EXPECT_FLOAT_EQ(sk.skins[0].inverse_binds[0][3][1], -1.0f);
  EXPECT_FLOAT_EQ(sk.skins[0].inverse_binds[1][3][1], -1.5f);
  EXPECT_FLOAT_EQ(sk.skins[0].inverse_binds[2][3][1], -2.0f);
  EXPECT_FLOAT_EQ(sk.skins[0].inverse_binds[2][1][1], 1.0f);
  // Bind pose == rest pose, so the mesh sits where its POSITION min/max say.
  EXPECT_NEAR(sk.bounds.min.y, 0.9f, 1e-5f);
  EXPECT_NEAR(sk.height, 0.9f, 1e-5f);
}

std::string base64_of(const std::vector<uint8_t>& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = bytes[i] << 16 | (i + 1 < bytes.size() ? bytes[i + 1] << 8 : 0) | (i + 2 < bytes.size() ? bytes[i + 2] : 0);
    out += k[v >> 18 & 63];
    out += k[v >> 12 & 63];
    out += i + 1 < bytes.size() ? k[v >> 6 & 63] : '=';
    out += i + 2 < bytes.size() ? k[v & 63] : '=';
  }
  return out;
}

bool has_warning(const Skeleton& sk, const std::string& part) {
  for (const auto& w : sk.warnings)
    if (w.find(part) != std::string::npos) return true;
  return false;
}

// Some exporters append to the BIN chunk (here the weights and the inverse bind matrices) without
// updating buffers[0].byteLength; three.js and Blender take buffer 0 as the whole chunk.
json appended_bin_json() {
  json j = rig_json();
  j["buffers"] = {{{"byteLength", 64}}};  // POSITION and JOINTS_0 only
  j["bufferViews"] = {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
                      {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 16}},
                      {{"buffer", 0}, {"byteOffset", 64}, {"byteLength", 64}},
                      {{"buffer", 0}, {"byteOffset", 128}, {"byteLength", 192}}};
  j["accessors"] = rig_accessors(3, 0, 1, 2);
  return j;
}

std::vector<uint8_t> appended_bin() {
  std::vector<uint8_t> bin = rig_positions();
  for (const auto& part : {rig_joints(), rig_weights(), rig_inverse_binds()})
    bin.insert(bin.end(), part.begin(), part.end());
  return bin;
}

TEST(GltfLoaderTest, GlbBufferIsTheWholeBinChunk) {
  Skeleton sk =
      load_skeleton_from_memory(make_glb(appended_bin_json(), appended_bin()), "appended.glb", "");
  expect_rig_skin(sk);
  EXPECT_EQ(sk.nodes[1].weighted, 1);  // read from the weights past byteLength
  EXPECT_EQ(sk.nodes[2].weighted, 1);
  EXPECT_EQ(sk.nodes[3].weighted, 0);
  EXPECT_TRUE(has_warning(sk, "buffers[0].byteLength is 64"))
      << testing::PrintToString(sk.warnings);
}

TEST(GltfLoaderTest, GlbBufferLongerThanItsChunkIsTheChunk) {
  // The other way round: a byteLength over the chunk, which tinygltf refuses outright; what the
  // skeleton reads lies inside the chunk.
  json j = appended_bin_json();
  j["buffers"][0]["byteLength"] = 1000;
  Skeleton sk = load_skeleton_from_memory(make_glb(j, appended_bin()), "long.glb", "");
  expect_rig_skin(sk);
  EXPECT_TRUE(has_warning(sk, "buffers[0].byteLength is 1000 but the BIN chunk holds 320 bytes"))
      << testing::PrintToString(sk.warnings);
}

TEST(GltfLoaderTest, GlbViewPastTheBinChunkIsRefused) {
  json j = appended_bin_json();
  j["bufferViews"][3]["byteLength"] = 256;  // the chunk ends 64 bytes earlier
  EXPECT_EQ(
      load_error(make_glb(j, appended_bin())),
      "damaged.glb: bufferViews[3] runs past the end of buffers[0] (needs 384 bytes, has 320)");
}

// What gltfpack -c writes: buffer 0 the BIN chunk (compressed streams, uncompressed inverse bind
// matrices), buffer 1 the data-less fallback that compressed bufferViews name, the extension
// required.
json meshopt_json() {
  json j = rig_json();
  j["asset"]["generator"] = "gltfpack 0.21";
  j["extensionsUsed"] = {"EXT_meshopt_compression", "KHR_mesh_quantization"};
  j["extensionsRequired"] = {"EXT_meshopt_compression", "KHR_mesh_quantization"};
  j["buffers"] = {
      {{"byteLength", 256}},
      {{"byteLength", 92}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}};
  auto compressed = [](int offset, int length, int stride, int source_offset, int source_length,
                       const char* mode) {
    json ext = {
        {"buffer", 0},          {"byteOffset", source_offset}, {"byteLength", source_length},
        {"byteStride", stride}, {"count", length / stride},    {"mode", mode}};
    return json{{"buffer", 1},
                {"byteOffset", offset},
                {"byteLength", length},
                {"extensions", {{"EXT_meshopt_compression", ext}}}};
  };
  j["bufferViews"] = {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 192}},
                      compressed(0, 48, 12, 192, 28, "ATTRIBUTES"),
                      compressed(48, 16, 4, 220, 12, "ATTRIBUTES"),
                      compressed(64, 16, 4, 232, 12, "ATTRIBUTES"),
                      compressed(80, 12, 2, 244, 10, "TRIANGLES")};
  j["bufferViews"][1]["byteStride"] = 12;
  j["bufferViews"][2]["byteStride"] = 4;
  j["bufferViews"][3]["byteStride"] = 4;
  j["accessors"] = rig_accessors(0, 1, 2, 3);
  j["accessors"][3]["componentType"] = kUnsignedByte;  // gltfpack stores weights as unorm8
  j["accessors"][3]["normalized"] = true;
  j["accessors"].push_back(
      {{"bufferView", 4}, {"componentType", kUnsignedShort}, {"count", 6}, {"type", "SCALAR"}});
  j["meshes"][0]["primitives"][0]["indices"] = 4;
  return j;
}

// The BIN chunk: inverse bind matrices, then stand-ins for the compressed streams.
std::vector<uint8_t> meshopt_bin() {
  std::vector<uint8_t> bin = rig_inverse_binds();
  for (int i = 0; i < 64; ++i) bin.push_back(static_cast<uint8_t>(0xa0 + i));
  return bin;
}

TEST(GltfLoaderTest, MeshoptCompressedGlbLoads) {
  Skeleton sk =
      load_skeleton_from_memory(make_glb(meshopt_json(), meshopt_bin()), "packed.glb", "");
  expect_rig_skin(sk);
  // The vertex streams are never decoded: no weights read, none taken from the chunk.
  for (int joint : {1, 2, 3}) EXPECT_EQ(sk.nodes[joint].weighted, -1) << joint;
}

TEST(GltfLoaderTest, MeshoptViewPastItsFallbackIsRefused) {
  // A fallback larger than the BIN chunk, as in most gltfpack output (the streams compress), with
  // a compressed view that does not fit it: its declared size still bounds the views.
  json j = meshopt_json();
  j["buffers"][1]["byteLength"] = 400;
  j["bufferViews"][2]["byteOffset"] = 396;
  EXPECT_EQ(
      load_error(make_glb(j, meshopt_bin())),
      "damaged.glb: bufferViews[2] runs past the end of buffers[1] (needs 412 bytes, has 400)");
}

// A rig whose images, textures, materials and morph targets (none of which recognition reads)
// are broken the ways damaged downloads and careless exporters break them.
json broken_extras_json() {
  json j = rig_json();
  j["buffers"] = {{{"byteLength", 320}}};
  j["bufferViews"] = {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 192}},
                      {{"buffer", 0}, {"byteOffset", 192}, {"byteLength", 48}},
                      {{"buffer", 0}, {"byteOffset", 240}, {"byteLength", 16}},
                      {{"buffer", 0}, {"byteOffset", 256}, {"byteLength", 64}}};
  j["accessors"] = rig_accessors(0, 1, 2, 3);
  j["images"] = {{{"bufferView", 42}, {"mimeType", "image/png"}},
                 {{"uri", "data:image/png;base64,"}},
                 {{"bufferView", 0}, {"uri", "skin.png"}}};
  j["textures"] = {{{"source", 0}}, {{"source", 7}}};
  j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 5}}}}}}};
  auto& prim = j["meshes"][0]["primitives"][0];
  prim["material"] = 3;
  prim["targets"] = {{{"POSITION", 99}}};
  return j;
}

std::vector<uint8_t> broken_extras_bin() {
  std::vector<uint8_t> bin = rig_inverse_binds();
  for (const auto& part : {rig_positions(), rig_joints(), rig_weights()})
    bin.insert(bin.end(), part.begin(), part.end());
  return bin;
}

TEST(GltfLoaderTest, BrokenPartsRecognitionNeverReadsAreWarnings) {
  Skeleton sk = load_skeleton_from_memory(make_glb(broken_extras_json(), broken_extras_bin()),
                                          "broken.glb", "");
  expect_rig_skin(sk);
  EXPECT_EQ(sk.nodes[3].weighted, 0);
  const std::string all = testing::PrintToString(sk.warnings);
  EXPECT_TRUE(has_warning(sk, "images[0].bufferView names bufferViews[42], which does not exist"))
      << all;
  EXPECT_TRUE(has_warning(sk, "images[1].uri is a data: URI that does not decode")) << all;
  EXPECT_TRUE(has_warning(sk, "images[2] has both a uri and a bufferView")) << all;
  EXPECT_TRUE(has_warning(sk, "textures[1].source names images[7], which does not exist")) << all;
  EXPECT_TRUE(has_warning(
      sk,
      "materials[0].pbrMetallicRoughness.baseColorTexture names textures[5], which does not exist"))
      << all;
  EXPECT_TRUE(
      has_warning(sk, "meshes[0].primitives[0].material names materials[3], which does not exist"))
      << all;
  EXPECT_TRUE(has_warning(
      sk, "meshes[0].primitives[0].targets[0].POSITION names accessors[99], which does not exist"))
      << all;
}

// What a file says goes back to its sender (an upload's report and errors) and to everyone (the
// catalog's bone names): a name or a quoted data: URI must not carry megabytes of it. Before:
// node names were kept whole, and tinygltf's error quoted an undecodable data: URI whole.
TEST(GltfLoaderTest, LongNamesAndQuotedDataAreCut) {
  json j = appended_bin_json();
  const std::string head = "Head" + std::string(100000, 'x');
  j["nodes"][3]["name"] = head;
  j["nodes"][2]["name"] = "Spine" + std::string(200, 'y') + "\u00e9\u00e9";  // cut between bytes of a character?
  Skeleton sk = load_skeleton_from_memory(make_glb(j, appended_bin()), "long-names.glb", "");
  EXPECT_EQ(sk.nodes[3].name, head.substr(0, 128));
  EXPECT_LE(sk.nodes[2].name.size(), 128u);
  EXPECT_EQ(sk.nodes[2].name.substr(0, 5), "Spine");
  EXPECT_EQ(sk.nodes[1].name, "Hips");
  EXPECT_TRUE(has_warning(sk, "2 node names over 128 bytes were cut to that length")) << testing::PrintToString(sk.warnings);

  json bad = appended_bin_json();
  bad["buffers"] = json::array({{{"byteLength", 4000000}, {"uri", "data:application/octet-stream;base64," + std::string(500000, 'A') + "!"}}});
  const std::string text = bad.dump();
  const std::string err = load_error(std::vector<uint8_t>(text.begin(), text.end()), "bad-uri.gltf");
  EXPECT_LT(err.size(), 1000u) << err.substr(0, 300);
  EXPECT_NE(err.find("characters)"), std::string::npos) << err.substr(0, 300);
}

TEST(GltfLoaderTest, BrokenSkeletonBesideBrokenImagesIsRefused) {
  // The lenience for images must not hide what the skeleton needs.
  json j = broken_extras_json();
  j["skins"][0]["inverseBindMatrices"] = 9;
  EXPECT_EQ(load_error(make_glb(j, broken_extras_bin())),
            "damaged.glb: skins[0].inverseBindMatrices names accessors[9], which does not exist (4 "
            "accessors)");
  j = broken_extras_json();
  j["accessors"][2]["count"] = 40;
  EXPECT_EQ(
      load_error(make_glb(j, broken_extras_bin())),
      "damaged.glb: accessors[2] runs past the end of bufferViews[2] (needs 160 bytes, has 16)");
}

// The rig as a .gltf whose one buffer is the file `uri` (320 bytes: broken_extras_bin's layout).
json external_rig(const std::string& uri) {
  json j = rig_json();
  j["buffers"] = {{{"byteLength", 320}, {"uri", uri}}};
  j["bufferViews"] = broken_extras_json()["bufferViews"];
  j["accessors"] = rig_accessors(0, 1, 2, 3);
  return j;
}

std::vector<uint8_t> bytes_of(const json& j) {
  const std::string text = j.dump();
  return std::vector<uint8_t>(text.begin(), text.end());
}

void write_file(const fs::path& p, const std::vector<uint8_t>& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

// No file is opened that the caller did not hand over or that lies outside the .gltf's folder
// (issue 26: a buffer uri naming /etc/passwd or a file in the working folder was read, and the
// message said whether it exists and how large it is).
class FileAccessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("embody_file_access_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cwd_ = fs::current_path();
  }
  void TearDown() override {
    fs::current_path(cwd_);
    fs::remove_all(dir_);
  }
  fs::path dir_, cwd_;
};

TEST_F(FileAccessTest, FromMemoryNoFileIsReadByAnyName) {
  // A valid buffer in the working folder, named by relative and absolute uri.
  write_file(dir_ / "secret.bin", broken_extras_bin());
  write_file(dir_ / "secret.png", {1, 2, 3});
  fs::current_path(dir_);
  const std::string absolute = (dir_ / "secret.bin").string();
  for (const std::string& uri : {std::string("secret.bin"), std::string("./secret.bin"), absolute,
                                 "file://" + absolute, std::string("secret.bin%00.png"), std::string("%73ecret.bin")}) {
    SCOPED_TRACE(uri);
    const auto bytes = bytes_of(external_rig(uri));
    for (const std::string& err : {load_error(bytes, "upload.gltf"),
                                   [&] {
                                     try {
                                       load_skeleton_from_memory(bytes, "upload.gltf", ExternalFiles{});
                                     } catch (const AvatarLoadError& e) {
                                       return std::string(e.what());
                                     }
                                     return std::string();
                                   }()}) {
      EXPECT_EQ(err.rfind("upload.gltf: missing buffer: buffers[0].uri \"", 0), 0u) << err;
      EXPECT_EQ(err.find("File size mismatch"), std::string::npos) << err;
    }
  }
  EXPECT_EQ(load_error(bytes_of(external_rig("secret.bin")), "upload.gltf"),
            "upload.gltf: missing buffer: buffers[0].uri \"secret.bin\" names a file, and this file came without "
            "its folder: its buffers must be inside it");
  EXPECT_EQ(load_error(bytes_of(external_rig(absolute)), "upload.gltf"),
            "upload.gltf: missing buffer: buffers[0].uri \"" + absolute +
                "\" is an absolute path: only files beside the .gltf are read");
  // An image in the working folder is not looked at: a warning, as for any missing image.
  json j = external_rig("data:application/octet-stream;base64,AA==");
  j["buffers"][0] = {{"byteLength", 320}, {"uri", "data:application/octet-stream;base64," + base64_of(broken_extras_bin())}};
  j["images"] = {{{"uri", "secret.png"}}};
  Skeleton sk = load_skeleton_from_memory(bytes_of(j), "upload.gltf", "");
  EXPECT_TRUE(has_warning(sk, "File not found : secret.png")) << testing::PrintToString(sk.warnings);
}

TEST_F(FileAccessTest, ExternalFilesAreAllTheLoaderSees) {
  ExternalFiles given;
  given.buffers["my%20rig.bin"] = broken_extras_bin();  // as the file writes it; tinygltf asks for "my rig.bin"
  json j = external_rig("my%20rig.bin");
  j["images"] = {{{"uri", "skin.png"}}, {{"uri", "other.png"}}};
  given.images.insert("skin.png");
  Skeleton sk = load_skeleton_from_memory(bytes_of(j), "given.gltf", given);
  expect_rig_skin(sk);
  EXPECT_EQ(sk.size_bytes, bytes_of(j).size() + 320);
  EXPECT_FALSE(has_warning(sk, "skin.png")) << testing::PrintToString(sk.warnings);
  EXPECT_TRUE(has_warning(sk, "other.png")) << testing::PrintToString(sk.warnings);
  // Not given: missing, whatever exists on disk.
  try {
    load_skeleton_from_memory(bytes_of(external_rig("other.bin")), "given.gltf", given);
    FAIL();
  } catch (const AvatarLoadError& e) {
    EXPECT_STREQ(e.what(), "given.gltf: missing buffer: buffers[0].uri \"other.bin\" is not among the files given with it");
  }
}

TEST_F(FileAccessTest, ReadExternalFilesStaysInsideTheFolder) {
  const fs::path model = dir_ / "model";
  const auto bin = broken_extras_bin();
  write_file(model / "scene.bin", bin);
  write_file(model / "sub" / "inner.bin", bin);
  write_file(model / "a b.bin", bin);
  write_file(model / "tex.png", {1});
  write_file(dir_ / "outside.bin", bin);
  write_file(dir_ / "outside.png", {1});
  fs::create_symlink(dir_ / "outside.bin", model / "link.bin");
  fs::create_symlink(dir_, model / "up");
  json j = external_rig("scene.bin");
  for (const std::string& uri : {std::string("../outside.bin"), (dir_ / "outside.bin").string(), std::string("link.bin"),
                                 std::string("up/outside.bin"), std::string("sub/inner.bin"), std::string("a%20b.bin"),
                                 std::string("sub/%2e%2e/scene.bin"), std::string("..%2foutside.bin"),
                                 std::string("file:scene.bin"), std::string("sub"), std::string("nothing.bin")})
    j["buffers"].push_back({{"byteLength", 320}, {"uri", uri}});
  j["images"] = {{{"uri", "tex.png"}}, {{"uri", "../outside.png"}}, {{"uri", "missing.png"}}, {{"uri", "up/outside.png"}}};
  write_file(model / "scene.gltf", bytes_of(j));
  const ExternalFiles files = read_external_files((model / "scene.gltf").string(), {});
  std::set<std::string> names;
  for (const auto& [uri, bytes] : files.buffers) {
    names.insert(uri);
    EXPECT_EQ(bytes, bin) << uri;
  }
  EXPECT_EQ(names, (std::set<std::string>{"scene.bin", "sub/inner.bin", "a%20b.bin"}));
  EXPECT_EQ(files.images, (std::set<std::string>{"tex.png"}));
  // The load says which buffer it could not have, and why.
  const std::string err = [&] {
    try {
      load_skeleton((model / "scene.gltf").string());
    } catch (const AvatarLoadError& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  EXPECT_NE(err.find("missing buffer: buffers[1].uri \"../outside.bin\" leaves the folder of the .gltf"), std::string::npos) << err;
}

TEST_F(FileAccessTest, LoadSkeletonReadsTheBufferBesideIt) {
  const fs::path gltf = dir_ / "model" / "scene.gltf";
  write_file(dir_ / "model" / "scene.bin", broken_extras_bin());
  write_file(gltf, bytes_of(external_rig("scene.bin")));
  Skeleton sk = load_skeleton(gltf.string());
  expect_rig_skin(sk);
  EXPECT_EQ(sk.size_bytes, fs::file_size(gltf) + 320);
  // The same from memory with its folder; without it, missing.
  expect_rig_skin(load_skeleton_from_memory(read_file(gltf), "scene.gltf", gltf.parent_path().string()));
  fs::current_path(gltf.parent_path());
  EXPECT_NE(load_error(read_file(gltf), "scene.gltf").find("came without its folder"), std::string::npos);
}

TEST_F(FileAccessTest, ExternalBuffersCountTowardMaxBytes) {
  const fs::path gltf = dir_ / "scene.gltf";
  write_file(dir_ / "scene.bin", broken_extras_bin());
  json j = external_rig("scene.bin");
  write_file(gltf, bytes_of(j));
  LoadOptions o;
  o.max_bytes = fs::file_size(gltf) + 320;
  expect_rig_skin(load_skeleton(gltf.string(), o));
  o.max_bytes -= 1;
  const std::string over = std::to_string(o.max_bytes + 1) +
                           " bytes with its external buffers and decoded data: URIs, over the limit of " +
                           std::to_string(o.max_bytes);
  EXPECT_THROW(read_external_files(gltf.string(), o), AvatarLoadError);
  try {
    load_skeleton(gltf.string(), o);
    FAIL();
  } catch (const AvatarLoadError& e) {
    EXPECT_EQ(std::string(e.what()), gltf.string() + ": " + over);
  }
  // Each buffer that names the file is a copy in the model: two count twice.
  j["buffers"].push_back(j["buffers"][0]);
  write_file(gltf, bytes_of(j));
  o.max_bytes = fs::file_size(gltf) + 400;
  EXPECT_THROW(load_skeleton(gltf.string(), o), AvatarLoadError);
  o.max_bytes = fs::file_size(gltf) + 640;
  expect_rig_skin(load_skeleton(gltf.string(), o));
}

TEST(GltfLoaderTest, DecodedDataUrisCountTowardMaxBytes) {
  json j = external_rig("data:application/octet-stream;base64," + base64_of(broken_extras_bin()));
  const auto bytes = bytes_of(j);
  LoadOptions o;
  o.max_bytes = bytes.size() + 400;  // the 320 decoded bytes, and the estimate's rounding
  expect_rig_skin(load_skeleton_from_memory(bytes, "embedded.gltf", "", o));
  o.max_bytes = bytes.size() + 100;
  try {
    load_skeleton_from_memory(bytes, "embedded.gltf", "", o);
    FAIL();
  } catch (const AvatarLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("bytes with its external buffers and decoded data: URIs, over the limit of"),
              std::string::npos)
        << e.what();
  }
}

// Two nodes share the mesh through two skins: both skins' weighted joints are marked, though
// the weights are read once.
TEST(GltfLoaderTest, SharedMeshMarksTheJointsOfEverySkin) {
  json j = appended_bin_json();
  j["skins"].push_back({{"joints", {3, 2, 1}}, {"inverseBindMatrices", 0}});
  j["nodes"].push_back({{"name", "Body2"}, {"mesh", 0}, {"skin", 1}});
  j["scenes"][0]["nodes"].push_back(5);
  Skeleton sk = load_skeleton_from_memory(make_glb(j, appended_bin()), "shared.glb", "");
  // Skin 0 weights joints 0 and 1 (Hips, Spine); skin 1's joints 0 and 1 are Head and Spine.
  EXPECT_EQ(sk.nodes[1].weighted, 1);
  EXPECT_EQ(sk.nodes[2].weighted, 1);
  EXPECT_EQ(sk.nodes[3].weighted, 1);
}

TEST(GltfLoaderTest, AccessorElementsReadAreBudgeted) {
  LoadOptions o;
  o.max_elements_read = 3 + 4 + 4 + 2 + 4;  // inverse binds, a visit, the weights' 4, the 2 joints mapped, a visit
  const auto glb = make_glb(appended_bin_json(), appended_bin());
  expect_rig_skin(load_skeleton_from_memory(glb, "budget.glb", "", o));
  o.max_elements_read -= 1;
  EXPECT_EQ(load_error(glb, "budget.glb", ""), "");
  try {
    load_skeleton_from_memory(glb, "budget.glb", "", o);
    FAIL();
  } catch (const AvatarLoadError& e) {
    EXPECT_STREQ(e.what(), "budget.glb: the skins and meshes ask for more than 16 accessor elements to be read, the limit");
  }
}

// A GLB buffer after the first without a uri is a placeholder (the glTF-Validator's
// valid_placeholder.glb): tinygltf 2.7 would copy the BIN chunk into it, or refuse it when it is
// longer. A stand-in of its declared size; views on it are checked, never read.
TEST(GltfLoaderTest, GlbPlaceholderBufferIsNeverRead) {
  json j = appended_bin_json();
  j["buffers"].push_back({{"byteLength", 1024}});
  j["bufferViews"].push_back({{"buffer", 1}, {"byteOffset", 1000}, {"byteLength", 24}});
  Skeleton sk = load_skeleton_from_memory(make_glb(j, appended_bin()), "placeholder.glb", "");
  expect_rig_skin(sk);
  EXPECT_TRUE(has_warning(sk, "buffers[1] has no uri and only buffers[0] is the BIN chunk: a placeholder, never read"))
      << testing::PrintToString(sk.warnings);
  // Its declared size still bounds the views on it.
  j["accessors"][1]["bufferView"] = 4;
  j["accessors"][1]["byteOffset"] = 16;
  EXPECT_EQ(load_error(make_glb(j, appended_bin())),
            "damaged.glb: accessors[1] runs past the end of bufferViews[4] (needs 64 bytes, has 24)");
}

// Found by the glTF fuzz target seeded with the glTF-Validator's assets: a skin's "skeleton"
// naming a node that does not exist was kept as it was (an index past the nodes in the Skeleton).
TEST(GltfLoaderTest, SkinSkeletonOutOfRangeIsIgnored) {
  json j = appended_bin_json();
  j["skins"][0]["skeleton"] = 99;
  Skeleton sk = load_skeleton_from_memory(make_glb(j, appended_bin()), "skeleton.glb", "");
  expect_rig_skin(sk);
  EXPECT_EQ(sk.skins[0].skeleton, -1);
  EXPECT_TRUE(has_warning(sk, "skins[0].skeleton names nodes[99], which does not exist: ignored"))
      << testing::PrintToString(sk.warnings);
  j["skins"][0]["skeleton"] = 1;
  EXPECT_EQ(load_skeleton_from_memory(make_glb(j, appended_bin()), "skeleton.glb", "").skins[0].skeleton, 1);
}

// Found by the glTF fuzz target: a GLB whose buffers[0] has no uri and 0 bytes made tinygltf 2.7
// throw std::out_of_range (data.at(0) of an empty vector) out of LoadBinaryFromMemory, past the
// AvatarLoadError every caller catches.
TEST(GltfLoaderTest, EmptyGlbBufferIsNoCrash) {
  json j = appended_bin_json();
  j["buffers"] = {{{"byteLength", 0}}};
  EXPECT_EQ(load_error(make_glb(j, appended_bin())),
            "damaged.glb: bufferViews[3] runs past the end of buffers[0] (needs 320 bytes, has 0)");
  json empty = {{"asset", {{"version", "2.0"}}}, {"buffers", {{{"byteLength", 0}}}}};
  Skeleton sk = load_skeleton_from_memory(make_glb(empty, {0, 0, 0, 0}), "empty.glb", "");
  EXPECT_TRUE(sk.nodes.empty());
  EXPECT_TRUE(has_warning(sk, "buffers[0] has no uri and 0 bytes: a placeholder, never read"))
      << testing::PrintToString(sk.warnings);
}

TEST(GltfLoaderTest, ChildrenListedTwiceAreRefused) {
  json j = appended_bin_json();
  j["nodes"][1]["children"] = {2, 2};
  EXPECT_EQ(load_error(make_glb(j, appended_bin())), "damaged.glb: nodes[1].children names nodes[2] twice");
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
