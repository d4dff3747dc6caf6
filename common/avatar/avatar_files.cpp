#include <embody/avatar/avatar_files.hpp>

#include <algorithm>
#include <system_error>

namespace embody {

std::vector<std::filesystem::path> avatar_files(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const auto ext = e.path().extension();
    if (e.is_regular_file() && (ext == ".glb" || ext == ".vrm" || ext == ".gltf")) out.push_back(e.path());
    else if (e.is_directory())
      for (const char* name : {"scene.gltf", "scene.glb"})
        if (fs::is_regular_file(e.path() / name)) out.push_back(e.path() / name);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace embody
