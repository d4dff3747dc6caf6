// Which files of a folder are avatars: the one rule the server's catalog, the command-line tool
// and the tests share.
#pragma once

#include <filesystem>
#include <vector>

namespace embody {

// Every avatar file of `dir`, sorted: *.glb, *.gltf, *.vrm at its top, and <sub>/scene.gltf (or
// scene.glb) for each folder in it (a glTF exported with its .bin and textures beside it). An
// unreadable folder gives none.
std::vector<std::filesystem::path> avatar_files(const std::filesystem::path& dir);

}  // namespace embody
