#include <embody/avatar/gltf_prescan.hpp>

#include <gtest/gtest.h>

#include <cstring>
#include <string>

namespace embody {
namespace {

// The pre-scan's error for `text` (a .gltf), or "" when it passes.
std::string prescan_error(const std::string& text, const LoadOptions& options = {}) {
  GltfParts parts;
  parts.json = text;
  try {
    prescan_gltf_json(parts, "x.gltf", options);
  } catch (const AvatarLoadError& e) {
    return e.what();
  }
  return "";
}

GltfOutline outline_of(const std::string& text, const LoadOptions& options = {}) {
  GltfParts parts;
  parts.json = text;
  return prescan_gltf_json(parts, "x.gltf", options);
}

std::string nested(size_t depth) {
  // The root object is level 1, "extras" opens level 2, each '[' one more.
  return R"({"asset":{"version":"2.0"},"extras":)" + std::string(depth - 1, '[') + std::string(depth - 1, ']') + "}";
}

std::string many(const std::string& key, const std::string& item, size_t n) {
  std::string text = R"({"asset":{"version":"2.0"},")" + key + R"(":[)";
  for (size_t i = 0; i < n; ++i) text += (i ? "," : "") + item;
  return text + "]}";
}

TEST(GltfPrescanTest, DepthUpToTheLimitPasses) {
  EXPECT_EQ(prescan_error(nested(64)), "");
  EXPECT_EQ(outline_of(nested(64)).depth, 64u);
  EXPECT_EQ(prescan_error(nested(65)), "x.gltf: the JSON nests deeper than 64 levels (at extras" +
                                           [] { std::string s; for (int i = 0; i < 63; ++i) s += "[0]"; return s; }() + ")");
  LoadOptions o;
  o.max_json_depth = 10;
  EXPECT_EQ(prescan_error(nested(10), o), "");
  EXPECT_NE(prescan_error(nested(11), o).find("deeper than 10 levels"), std::string::npos);
  o.max_json_depth = 0;  // never unlimited: the default
  EXPECT_NE(prescan_error(nested(65), o).find("deeper than 64 levels"), std::string::npos);
}

TEST(GltfPrescanTest, DeepTextIsRefusedWithoutRecursion) {
  // Two million levels: a recursive parser would need far more stack than a thread has.
  const std::string text = R"({"a":)" + std::string(2000000, '[');
  EXPECT_NE(prescan_error(text).find("nests deeper than 64 levels"), std::string::npos);
}

TEST(GltfPrescanTest, CountsAtTheLimitPassAndOneMoreIsRefused) {
  LoadOptions o;
  o.max_nodes = 3;
  EXPECT_EQ(prescan_error(many("nodes", "{}", 3), o), "");
  EXPECT_EQ(prescan_error(many("nodes", "{}", 4), o), "x.gltf: 4 nodes, over the limit of 3");
  o.max_nodes = 0;  // no limit
  EXPECT_EQ(prescan_error(many("nodes", "{}", 30000), o), "");
  EXPECT_EQ(outline_of(many("nodes", "{}", 30000), o).nodes, 30000u);
  // Totals over all members: primitives of every mesh, joints of every skin.
  o = {};
  o.max_primitives = 3;
  EXPECT_EQ(prescan_error(many("meshes", R"({"primitives":[{},{}]})", 2), o),
            "x.gltf: 4 mesh primitives, over the limit of 3");
  o = {};
  o.max_skin_joints = 5;
  EXPECT_EQ(prescan_error(many("skins", R"({"joints":[0,0,0]})", 2), o), "x.gltf: 6 skin joints, over the limit of 5");
}

TEST(GltfPrescanTest, ValuesAndExtensionValuesAreBounded) {
  LoadOptions o;
  o.max_json_values = 100;
  EXPECT_EQ(prescan_error(many("padding", "0", 90), o), "");
  EXPECT_EQ(prescan_error(many("padding", "0", 100), o), "x.gltf: the JSON holds more than 100 values, the limit");
  o = {};
  o.max_extension_values = 10;
  EXPECT_EQ(prescan_error(many("extras", "0", 9), o), "");  // the array and its 9 numbers
  EXPECT_EQ(prescan_error(many("extras", "0", 10), o),
            "x.gltf: extras and extensions hold more than 10 values, the limit");
  EXPECT_EQ(prescan_error(R"({"nodes":[{"extensions":{"X":[1,2,3,4,5,6,7,8,9,10]}}]})", o),
            "x.gltf: extras and extensions hold more than 10 values, the limit");
  o.max_json_bytes = 20;
  EXPECT_EQ(prescan_error(R"({"asset":{"version":"2.0"}})", o), "x.gltf: the JSON text is 27 bytes, over the limit of 20");
}

TEST(GltfPrescanTest, SizeFieldsMustBeNonNegativeIntegersWithinTwoTo53) {
  auto accessor = [](const std::string& field) {
    return R"({"buffers":[{"byteLength":64}],"bufferViews":[{"buffer":0,"byteLength":64}],)"
           R"("accessors":[{"bufferView":0,"componentType":5126,"type":"VEC4",)" + field + "}]}";
  };
  EXPECT_EQ(prescan_error(accessor(R"("count":4)")), "");
  EXPECT_EQ(prescan_error(accessor(R"("count":-0)")), "");  // "-0" is 0
  EXPECT_EQ(prescan_error(accessor(R"("count":5)")),
            "x.gltf: accessors[0].count is 5, more than the file's buffers could hold (64 bytes)");
  EXPECT_EQ(prescan_error(accessor(R"("count":-3)")), "x.gltf: accessors[0].count is -3, negative");
  EXPECT_EQ(prescan_error(accessor(R"("count":2.5)")), "x.gltf: accessors[0].count is 2.5, not an integer");
  EXPECT_EQ(prescan_error(accessor(R"("count":1,"byteOffset":9007199254740993)")),
            "x.gltf: accessors[0].byteOffset is 9007199254740993, over 2^53 (past the end of any buffer)");
  EXPECT_EQ(prescan_error(accessor(R"("count":1,"byteOffset":65)")),
            "x.gltf: accessors[0].byteOffset is 65, past the end of the file's buffers (64 bytes)");
  EXPECT_EQ(prescan_error(R"({"bufferViews":[{"buffer":0,"byteLength":1,"byteStride":-4}]})"),
            "x.gltf: bufferViews[0].byteStride is -4, negative");
  // A field of the same name somewhere else is not one of these.
  EXPECT_EQ(prescan_error(R"({"nodes":[{"extras":{"count":-1,"byteOffset":1.5}}]})"), "");
  // Without a bufferView (zeros or Draco): within 32 bits.
  EXPECT_EQ(prescan_error(R"({"accessors":[{"componentType":5126,"type":"VEC3","count":4294967295}]})"), "");
  EXPECT_EQ(prescan_error(R"({"accessors":[{"componentType":5126,"type":"VEC3","count":4294967296}]})"),
            "x.gltf: accessors[0].count is 4294967296, more than any mesh can index (4294967295)");
}

TEST(GltfPrescanTest, IndicesMustFitTinygltfsInt) {
  EXPECT_EQ(prescan_error(R"({"nodes":[{"mesh":2147483647,"children":[-1]}]})"), "");  // the loader says why
  EXPECT_EQ(prescan_error(R"({"nodes":[{"mesh":2147483648}]})"),
            "x.gltf: nodes[0].mesh is 2147483648, not an index (outside 32 bits)");
  EXPECT_EQ(prescan_error(R"({"meshes":[{"primitives":[{"targets":[{"POSITION":-2147483649}]}]}]})"),
            "x.gltf: meshes[0].primitives[0].targets[0].POSITION is -2147483649, not an index (outside 32 bits)");
  EXPECT_EQ(prescan_error(R"({"scenes":[{"nodes":[0,1.5]}]})"), "x.gltf: scenes[0].nodes[1] is 1.5, not an integer");
}

TEST(GltfPrescanTest, SparseCountsAreBounded) {
  const std::string head = R"({"buffers":[{"byteLength":64}],"accessors":[{"bufferView":0,"componentType":5126,"type":"SCALAR","count":4,"sparse":)";
  EXPECT_EQ(prescan_error(head + R"({"count":4,"indices":{"bufferView":0,"componentType":5121},"values":{"bufferView":0}}}]})"), "");
  EXPECT_EQ(prescan_error(head + R"({"count":5,"indices":{"bufferView":0,"componentType":5121},"values":{"bufferView":0}}}]})"),
            "x.gltf: accessors[0].sparse.count is 5, more than the accessor's count (4)");
  EXPECT_EQ(prescan_error(head + R"({"count":1,"indices":{"bufferView":0,"byteOffset":2147483648},"values":{"bufferView":0}}}]})"),
            "x.gltf: accessors[0].sparse.indices.byteOffset is 2147483648, over 2147483647");
}

TEST(GltfPrescanTest, TwoMembersOfOneArrayNameAreRefused) {
  EXPECT_EQ(prescan_error(R"({"nodes":[{}],"asset":{},"nodes":[]})"), "x.gltf: the JSON has two \"nodes\" members");
  EXPECT_EQ(prescan_error(R"({"nodes":[{"nodes":[]}],"extras":{"nodes":[]}})"), "");  // not at the root
}

TEST(GltfPrescanTest, FileUrisAndEmbeddedBytesAreCollected) {
  const GltfOutline o = outline_of(
      R"({"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AAAAAA=="},)"
      R"({"byteLength":8,"uri":"a%20b.bin"}],"images":[{"uri":"tex.png"},{"uri":"data:image/png;base64,AAAA"},{"bufferView":0}]})");
  ASSERT_EQ(o.buffer_files.size(), 1u);
  EXPECT_EQ(o.buffer_files[0].index, 1u);
  EXPECT_EQ(o.buffer_files[0].uri, "a%20b.bin");
  ASSERT_EQ(o.image_files.size(), 1u);
  EXPECT_EQ(o.image_files[0].uri, "tex.png");
  // At most: 8 base64 characters are 6 bytes, 4 are 3 (each estimate rounds up by 3).
  EXPECT_GE(o.embedded_bytes, 4u + 3u);
  EXPECT_LE(o.embedded_bytes, 6u + 3u + 3u + 3u);
}

TEST(GltfPrescanTest, GlbBuffersWithoutUriBeyondTheFirstCountAsCopies) {
  GltfParts parts;
  parts.binary = true;
  const std::vector<uint8_t> chunk(1000);
  parts.bin = chunk;
  const std::string text = R"({"buffers":[{"byteLength":1000},{"byteLength":600},{"byteLength":5000}]})";
  parts.json = text;
  EXPECT_EQ(prescan_gltf_json(parts, "x.glb", {}).embedded_bytes, 600u + 1000u);
}

TEST(GltfPrescanTest, InvalidJsonIsRefusedWithAShortMessage) {
  const std::string unterminated = R"({"a":")" + std::string(100000, 'x');
  const std::string err = prescan_error(unterminated);
  EXPECT_EQ(err.rfind("x.gltf: invalid JSON: ", 0), 0u) << err.substr(0, 200);
  EXPECT_LT(err.size(), 400u);
  EXPECT_NE(prescan_error("{\"a\":1} x").find("invalid JSON"), std::string::npos);
}

std::vector<uint8_t> glb_bytes(uint32_t length, uint32_t json_length, const std::string& json,
                               const std::vector<uint8_t>& after = {}) {
  std::vector<uint8_t> out = {'g', 'l', 'T', 'F', 2, 0, 0, 0};
  auto u32 = [&](uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  };
  u32(length);
  u32(json_length);
  out.insert(out.end(), {'J', 'S', 'O', 'N'});
  out.insert(out.end(), json.begin(), json.end());
  out.insert(out.end(), after.begin(), after.end());
  return out;
}

std::string split_error(const std::vector<uint8_t>& bytes) {
  try {
    split_gltf_file(bytes, "x.glb");
  } catch (const AvatarLoadError& e) {
    return e.what();
  }
  return "";
}

TEST(GltfPrescanTest, GlbChunksMustLieInsideTheFile) {
  std::string json = R"({"asset":{"version":"2.0"}})";
  json.resize(32, ' ');  // padded as GLB pads it
  std::vector<uint8_t> bin = {12, 0, 0, 0, 'B', 'I', 'N', 0};
  bin.resize(20, 7);
  auto whole = glb_bytes(20 + 32 + 20, 32, json, bin);
  EXPECT_EQ(split_error(whole), "");
  const GltfParts parts = split_gltf_file(whole, "x.glb");
  EXPECT_EQ(parts.json, json);
  EXPECT_EQ(parts.bin.size(), 12u);
  EXPECT_EQ(parts.bin[0], 7);
  // The BIN chunk 8 bytes too long: inside the length without its header, past it with it.
  bin[0] = 20;
  EXPECT_EQ(split_error(glb_bytes(72, 32, json, bin)),
            "x.glb: GLB: the chunk after the JSON chunk says 20 bytes, 12 are left in the file's length");
  // A JSON length that wraps 32-bit sums: 20 + length = 2^32.
  EXPECT_EQ(split_error(glb_bytes(72, 0xFFFFFFEC, json, bin)),
            "x.glb: GLB: the JSON chunk's 4294967276 bytes run past the file's length (72 bytes)");
  EXPECT_EQ(split_error(glb_bytes(53, 32, json, {1})), "x.glb: GLB: 1 bytes after the JSON chunk, too few for a chunk header");
  EXPECT_EQ(split_error(glb_bytes(52, 0, json)), "x.glb: GLB: the JSON chunk is empty");
  EXPECT_EQ(split_error(glb_bytes(19, 32, json)),
            "x.glb: truncated GLB: the header says 19 bytes, the header and the JSON chunk's header need 20");
  // Bytes past the header's length are no chunk.
  auto trailing = glb_bytes(52, 32, json, {1, 2, 3});
  EXPECT_EQ(split_error(trailing), "");
}

// Found by the glTF fuzz target: a GLB whose JSON chunk is one number or string (no '{' check
// for a GLB) made the pre-scan look at the frame of a container that was not there.
TEST(GltfPrescanTest, JsonThatIsOneValueIsRefused) {
  for (const std::string text : {"0", "\"uri\"", "[1]", "null", "-3", "1.5"}) {
    SCOPED_TRACE(text);
    EXPECT_EQ(prescan_error(text), "x.gltf: the JSON text is not an object");
    std::string padded = text;
    padded.resize((text.size() + 3) / 4 * 4, ' ');
    auto glb = glb_bytes(static_cast<uint32_t>(20 + padded.size()), static_cast<uint32_t>(padded.size()), padded);
    const GltfParts parts = split_gltf_file(glb, "x.glb");
    EXPECT_THROW(prescan_gltf_json(parts, "x.glb", {}), AvatarLoadError);
  }
}

TEST(GltfPrescanTest, TextThatIsNotAnObjectIsNoGltf) {
  const std::string text = "  [1]";
  EXPECT_EQ(split_error(std::vector<uint8_t>(text.begin(), text.end())),
            "x.glb: not a glTF file (neither GLB magic nor a JSON object)");
}

}  // namespace
}  // namespace embody
