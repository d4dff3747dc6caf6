// Where tests find the shared corpus and the project's own files.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

namespace embody::test {

inline std::filesystem::path source_dir() { return EMBODY_SOURCE_DIR; }
inline std::filesystem::path binary_dir() { return EMBODY_BINARY_DIR; }

// The corpus folder: EMBODY_CORPUS when set, else ../shared/corpus beside the checkout.
// nullopt when it is not there (a user's machine): tests that need it skip with a clear message.
inline std::optional<std::filesystem::path> corpus_dir() {
  std::filesystem::path p;
  if (const char* env = std::getenv("EMBODY_CORPUS"); env && *env) p = env;
  else p = source_dir().parent_path() / "shared" / "corpus";
  std::error_code ec;
  if (std::filesystem::is_directory(p / "avatars", ec)) return p;
  return std::nullopt;
}

inline std::string corpus_missing_message() {
  return "corpus not found (set EMBODY_CORPUS to the folder holding avatars/, labels/, motions/)";
}

// Every avatar file of a folder of avatars: *.glb, *.gltf, *.vrm at the top, and <dir>/scene.gltf.
std::vector<std::filesystem::path> avatar_files(const std::filesystem::path& dir);

}  // namespace embody::test

#include <embody/avatar/avatar_files.hpp>

inline std::vector<std::filesystem::path> embody::test::avatar_files(const std::filesystem::path& dir) {
  return embody::avatar_files(dir);
}
