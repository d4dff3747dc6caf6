// The hostile-file corpus (tests/hostile/make_hostile.py, issue 26), one test per file: each is
// refused with AvatarLoadError whose message says what the manifest says (and never what it
// forbids: a path attack must not learn whether a file exists or how large it is), or loads
// harmlessly where the manifest says so; from memory without a folder (an upload), from disk
// (a file in assets/avatars) and under the default options (anything but a crash or another
// exception). A file the manifest marks "container" or "prescan" is refused by
// split_gltf_file / prescan_gltf_json alone, before tinygltf or nlohmann builds anything.
//
// Before this change (the same files through the old loader, by hand): the deep-JSON files killed
// the process (SIGSEGV), the wrapped counts and offsets crashed it or read heap bytes into the
// bounds, the path files read /etc/passwd and said its size, duplicate children hung it.
#include <embody/avatar/gltf_loader.hpp>
#include <embody/avatar/gltf_prescan.hpp>

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "test_paths.hpp"

namespace embody {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path hostile_dir() { return EMBODY_HOSTILE_CORPUS; }

std::vector<uint8_t> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

json read_manifest() {
  std::ifstream in(hostile_dir() / "manifest.json");
  json m = json::parse(in, nullptr, false);
  return m.is_object() ? m : json::object();
}

struct HostileFile {
  std::string file, cls, expect, stage, note;
  std::vector<std::string> mentions, forbids;
  json options;  // the server's, with the file's own overrides
};

// GoogleTest prints a parameter of a failed test with this (the bytes of the struct otherwise).
void PrintTo(const HostileFile& f, std::ostream* os) { *os << f.file; }

std::vector<HostileFile> hostile_files() {
  std::vector<HostileFile> out;
  const json m = read_manifest();
  if (!m.contains("files")) return out;
  for (const auto& e : m["files"]) {
    HostileFile f;
    f.file = e.value("file", "");
    f.cls = e.value("class", "");
    f.expect = e.value("expect", "");
    f.stage = e.value("stage", "load");
    f.note = e.value("note", "");
    f.mentions = e.value("mentions", std::vector<std::string>{});
    f.forbids = e.value("forbids", std::vector<std::string>{});
    f.options = m.value("options", json::object());
    if (e.contains("options")) f.options.update(e["options"]);
    out.push_back(std::move(f));
  }
  return out;
}

// LoadOptions from the manifest's names (the struct's own field names).
LoadOptions options_from(const json& o) {
  LoadOptions options;
  const std::pair<const char*, size_t LoadOptions::*> fields[] = {
      {"max_bytes", &LoadOptions::max_bytes},
      {"max_json_depth", &LoadOptions::max_json_depth},
      {"max_json_bytes", &LoadOptions::max_json_bytes},
      {"max_json_values", &LoadOptions::max_json_values},
      {"max_extension_values", &LoadOptions::max_extension_values},
      {"max_nodes", &LoadOptions::max_nodes},
      {"max_accessors", &LoadOptions::max_accessors},
      {"max_meshes", &LoadOptions::max_meshes},
      {"max_primitives", &LoadOptions::max_primitives},
      {"max_morph_targets", &LoadOptions::max_morph_targets},
      {"max_skins", &LoadOptions::max_skins},
      {"max_skin_joints", &LoadOptions::max_skin_joints},
      {"max_buffer_views", &LoadOptions::max_buffer_views},
      {"max_buffers", &LoadOptions::max_buffers},
      {"max_images", &LoadOptions::max_images},
      {"max_textures", &LoadOptions::max_textures},
      {"max_samplers", &LoadOptions::max_samplers},
      {"max_materials", &LoadOptions::max_materials},
      {"max_animations", &LoadOptions::max_animations},
      {"max_animation_channels", &LoadOptions::max_animation_channels},
      {"max_scenes", &LoadOptions::max_scenes},
      {"max_cameras", &LoadOptions::max_cameras},
      {"max_elements_read", &LoadOptions::max_elements_read}};
  for (const auto& [name, field] : fields)
    if (o.contains(name)) options.*field = o[name].get<size_t>();
  return options;
}

// What one load did: loaded (with its warnings) or refused (with its message).
struct Outcome {
  bool loaded = false;
  std::string message;
  std::vector<std::string> warnings;
};

Outcome attempt(const std::function<Skeleton()>& load) {
  Outcome o;
  try {
    Skeleton sk = load();
    o.loaded = true;
    o.warnings = sk.warnings;
  } catch (const AvatarLoadError& e) {
    o.message = e.what();
  }
  // Anything else escapes to GoogleTest, which fails the test naming the exception.
  return o;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string all;
  for (const auto& l : lines) all += l + "\n";
  return all;
}

// Checks one outcome against the manifest's entry; `how` says which way the file was loaded.
void expect_as_manifest_says(const HostileFile& f, const Outcome& o, const std::string& how) {
  SCOPED_TRACE(how);
  if (f.expect == "loads") {
    ASSERT_TRUE(o.loaded) << "refused: " << o.message;
    const std::string warnings = joined(o.warnings);
    for (const auto& m : f.mentions) EXPECT_NE(warnings.find(m), std::string::npos) << m << "\nin\n" << warnings;
    return;
  }
  ASSERT_FALSE(o.loaded) << "loaded: " << joined(o.warnings);
  EXPECT_LT(o.message.size(), 2000u) << o.message.substr(0, 300);  // messages go back to senders
  for (const auto& m : f.mentions) EXPECT_NE(o.message.find(m), std::string::npos) << m << "\nin\n" << o.message;
  for (const auto& m : f.forbids) EXPECT_EQ(o.message.find(m), std::string::npos) << m << "\nin\n" << o.message;
}

class HostileFileTest : public ::testing::TestWithParam<HostileFile> {};

TEST_P(HostileFileTest, IsAnsweredAsTheManifestSays) {
  const HostileFile& f = GetParam();
  SCOPED_TRACE(f.file + ": " + f.note);
  const fs::path path = hostile_dir() / f.file;
  const std::vector<uint8_t> bytes = read_bytes(path);
  ASSERT_FALSE(bytes.empty()) << path;
  const LoadOptions options = options_from(f.options);
  // 1. An upload: bytes, no folder.
  expect_as_manifest_says(f, attempt([&] { return load_skeleton_from_memory(bytes, f.file, "", options); }),
                          "from memory, no folder");
  // 2. The same file in assets/avatars: from disk, its folder at hand.
  expect_as_manifest_says(f, attempt([&] { return load_skeleton(path.string(), options); }), "from disk");
  // 3. Under the defaults (embody-avatar, the server's start): answered, whichever way.
  const Outcome o = attempt([&] { return load_skeleton_from_memory(bytes, f.file, "", LoadOptions{}); });
  if (!o.loaded) {
    EXPECT_FALSE(o.message.empty());
  }
}

// The files the container check or the pre-scan must refuse on their own.
std::vector<HostileFile> prescan_files() {
  std::vector<HostileFile> out;
  for (auto& f : hostile_files())
    if (f.stage == "container" || f.stage == "prescan") out.push_back(std::move(f));
  return out;
}

class HostilePrescanTest : public ::testing::TestWithParam<HostileFile> {};

TEST_P(HostilePrescanTest, RefusesBeforeAnyParse) {
  const HostileFile& f = GetParam();
  SCOPED_TRACE(f.file + ": " + f.note);
  const std::vector<uint8_t> bytes = read_bytes(hostile_dir() / f.file);
  const LoadOptions options = options_from(f.options);
  std::string message;
  try {
    const GltfParts parts = split_gltf_file(bytes, f.file);
    if (f.stage == "prescan") prescan_gltf_json(parts, f.file, options);
  } catch (const AvatarLoadError& e) {
    message = e.what();
  }
  ASSERT_FALSE(message.empty()) << "the " << f.stage << " let it through";
  for (const auto& m : f.mentions) EXPECT_NE(message.find(m), std::string::npos) << m << "\nin\n" << message;
}

std::string test_name(const testing::TestParamInfo<HostileFile>& info) {
  std::string name = info.param.file;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(Corpus, HostileFileTest, testing::ValuesIn(hostile_files()), test_name);
INSTANTIATE_TEST_SUITE_P(Corpus, HostilePrescanTest, testing::ValuesIn(prescan_files()), test_name);

// The corpus covers what issue 26 names and what an attacker tries next.
TEST(HostileCorpusTest, CoversEveryAttackClass) {
  std::set<std::string> classes;
  for (const auto& f : hostile_files()) classes.insert(f.cls);
  for (const char* c : {"deep_json", "huge_numbers", "byte_stride", "sparse", "glb_chunks", "images", "paths",
                        "many", "work", "node_tree", "strings", "vrm", "bad_values"})
    EXPECT_TRUE(classes.count(c)) << c;
  EXPECT_GE(hostile_files().size(), 150u);
}

// The 300,000 empty nodes (0.9 MB): refused by the pre-scan, so tinygltf never builds
// them (the process went from 10 MB to 270 MB resident before the node limit said no), under the
// server's limit and under the defaults alike.
TEST(HostileCorpusTest, ThreeHundredThousandNodesAreRefusedBeforeTinygltf) {
  const std::vector<uint8_t> bytes = read_bytes(hostile_dir() / "nodes_300000.gltf");
  ASSERT_GT(bytes.size(), 800000u);
  const GltfParts parts = split_gltf_file(bytes, "nodes.gltf");
  LoadOptions server;
  server.max_nodes = 5000;
  for (const LoadOptions& options : {server, LoadOptions{}}) {
    try {
      prescan_gltf_json(parts, "nodes.gltf", options);
      FAIL() << "the pre-scan let 300,000 nodes through";
    } catch (const AvatarLoadError& e) {
      EXPECT_EQ(std::string(e.what()),
                "nodes.gltf: 300000 nodes, over the limit of " + std::to_string(options.max_nodes));
    }
  }
}

}  // namespace
}  // namespace embody
