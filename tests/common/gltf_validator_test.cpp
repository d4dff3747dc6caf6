// The Khronos glTF-Validator's own test assets (../shared/corpus/gltf-validator: 372 .gltf/.glb
// files, most deliberately invalid, each beside the reference validator's report): every one is
// answered, loaded or refused with AvatarLoadError and a message, from disk (a file in
// assets/avatars) and from memory without its folder (an upload); nothing else is thrown and
// nothing crashes. Of those the reference reports no error for, the loader refuses only the few
// that tinygltf 2.7 cannot load (kTinygltfCannotLoad says which and why).
#include <embody/avatar/gltf_loader.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "test_paths.hpp"

namespace embody {
namespace {

namespace fs = std::filesystem;

// Files the reference validator finds no error in that tinygltf 2.7 refuses (the old loader
// refused the same ones), by path under gltf-validator/base/data/.
const std::map<std::string, std::string> kTinygltfCannotLoad = {
    {"accessor/unknown_type.gltf", "an accessor type tinygltf does not know (\"NotaVEC3\"), which the reference only warns about"},
    {"accessor/valid.gltf", "a .gltf buffer without a uri (its data comes by other means): tinygltf wants a uri"},
    {"buffer/custom_property.gltf", "a .gltf buffer without a uri"},
    {"root/named_objects.gltf", "a .gltf buffer without a uri"},
    {"root/unused_objects.gltf", "a .gltf buffer without a uri"},
    {"buffer/data_uri.glb", "a data: URI that is not base64: tinygltf decodes only base64 and looks for a file of that name"},
    {"buffer/non_relative_uri.gltf", "an http:// buffer: tinygltf has no network, and the loader reads no URL"},
    {"json/integer_written_as_float.gltf",
     "a byteLength written 1e0: tinygltf refuses a required size that is no unsigned integer (and reads an optional "
     "one as 0); the pre-scan refuses it first"},
    {"mesh/valid.gltf", "an indices accessor without a bufferView: tinygltf 2.7 refuses it (\"invalid bufferView\")"},
};

std::vector<uint8_t> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

// The reference validator's error count for `file`; -1 without a report.
int reference_errors(const fs::path& file) {
  std::ifstream in(file.string() + ".report.json");
  const auto report = nlohmann::json::parse(in, nullptr, false);
  if (!report.is_object() || !report.contains("issues") || !report["issues"].is_object()) return -1;
  return report["issues"].value("numErrors", -1);
}

class ValidatorAssetsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto corpus = test::corpus_dir();
    if (!corpus || !fs::is_directory(*corpus / "gltf-validator"))
      GTEST_SKIP() << "the glTF-Validator's assets are not here (" << test::corpus_missing_message()
                   << ", with gltf-validator/)";
    root_ = *corpus / "gltf-validator";
    for (const auto& e : fs::recursive_directory_iterator(root_))
      if (e.is_regular_file() && (e.path().extension() == ".gltf" || e.path().extension() == ".glb"))
        files_.push_back(e.path());
    std::sort(files_.begin(), files_.end());
  }
  fs::path root_;
  std::vector<fs::path> files_;
};

TEST_F(ValidatorAssetsTest, EveryAssetIsAnswered) {
  ASSERT_GE(files_.size(), 372u);
  size_t loaded = 0, refused = 0, valid = 0;
  std::vector<std::string> valid_refused;
  for (const auto& file : files_) {
    const std::string rel = fs::relative(file, root_ / "base" / "data").generic_string();
    SCOPED_TRACE(rel);
    const int errors = reference_errors(file);
    std::string message;
    bool ok = false;
    try {
      load_skeleton(file.string());
      ok = true;
    } catch (const AvatarLoadError& e) {
      message = e.what();
      EXPECT_GT(message.size(), file.string().size() + 2) << "an empty message";
    }
    (ok ? loaded : refused) += 1;
    if (errors == 0) {
      ++valid;
      if (!ok) {
        valid_refused.push_back(rel + ": " + message.substr(file.string().size() + 2));
        EXPECT_TRUE(kTinygltfCannotLoad.count(rel)) << "the reference finds no error, refused: " << message;
      }
    }
    // An upload of the same bytes: answered too (buffers beside it are then missing).
    try {
      load_skeleton_from_memory(read_bytes(file), file.filename().string(), "");
    } catch (const AvatarLoadError& e) {
      EXPECT_GT(std::string(e.what()).size(), file.filename().string().size() + 2);
    }
  }
  std::printf("glTF-Validator assets: %zu, loaded %zu, refused %zu; the reference finds no error in %zu, of which "
              "the loader refuses %zu (tinygltf 2.7 cannot load them):\n",
              files_.size(), loaded, refused, valid, valid_refused.size());
  for (const auto& r : valid_refused) std::printf("  %s\n", r.c_str());
  EXPECT_LE(valid_refused.size(), kTinygltfCannotLoad.size());
}

}  // namespace
}  // namespace embody
