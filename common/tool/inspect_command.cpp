// `embody-avatar inspect [--json] FILE...`: what the loader sees in a file.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include <embody/avatar/gltf_loader.hpp>

namespace embody::tool {
namespace {

nlohmann::json vec_json(const vec3& v) { return {v.x, v.y, v.z}; }

nlohmann::json skeleton_json(const Skeleton& sk) {
  nlohmann::json nodes = nlohmann::json::array();
  for (size_t i = 0; i < sk.nodes.size(); ++i) {
    const auto& n = sk.nodes[i];
    nodes.push_back({{"index", i},
                     {"name", n.name},
                     {"parent", n.parent},
                     {"children", n.children},
                     {"joint", n.is_joint},
                     {"weighted", n.weighted},
                     {"world_position", vec_json(n.world_position())}});
  }
  nlohmann::json skins = nlohmann::json::array();
  for (const auto& s : sk.skins) skins.push_back({{"name", s.name}, {"joints", s.joints}});
  nlohmann::json out = {{"file", sk.source},
                        {"size_bytes", sk.size_bytes},
                        {"height", sk.height},
                        {"bounds", {{"min", vec_json(sk.bounds.min)}, {"max", vec_json(sk.bounds.max)}}},
                        {"roots", sk.roots},
                        {"joint_count", sk.joint_count()},
                        {"skins", skins},
                        {"nodes", nodes},
                        {"warnings", sk.warnings}};
  if (sk.vrm) out["vrm"] = {{"version", sk.vrm->version}, {"bones", sk.vrm->bones}};
  return out;
}

void print_tree(const Skeleton& sk, int node, int indent) {
  const auto& n = sk.nodes[node];
  vec3 p = n.world_position();
  std::printf("%*s[%d] %s%s%s  (%.3f, %.3f, %.3f)\n", indent * 2, "", node,
              n.name.empty() ? "<unnamed>" : n.name.c_str(), n.is_joint ? "  joint" : "",
              n.is_joint && n.weighted == 0 ? " unweighted" : "", p.x, p.y, p.z);
  for (int c : n.children) print_tree(sk, c, indent + 1);
}

}  // namespace

int inspect_command(const Args& args) {
  bool json = false;
  std::vector<std::string> files;
  for (const auto& a : args) {
    if (a == "--json") json = true;
    else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "embody-avatar inspect: unknown option '%s'\n", a.c_str());
      return 2;
    } else files.push_back(a);
  }
  if (files.empty()) {
    std::fputs("usage: embody-avatar inspect [--json] FILE...\n", stderr);
    return 2;
  }
  int status = 0;
  nlohmann::json all = nlohmann::json::array();
  for (const auto& f : files) {
    try {
      Skeleton sk = load_skeleton(f);
      if (json) {
        all.push_back(skeleton_json(sk));
      } else {
        std::printf("%s: %zu nodes, %zu joints, %zu skins, height %.3f, %zu bytes%s\n", f.c_str(), sk.nodes.size(),
                    sk.joint_count(), sk.skins.size(), sk.height, sk.size_bytes,
                    sk.vrm ? (sk.vrm->version ? ", VRM 1.0" : ", VRM 0.x") : "");
        for (int r : sk.roots) print_tree(sk, r, 1);
        for (const auto& w : sk.warnings) std::printf("  warning: %s\n", w.c_str());
      }
    } catch (const AvatarLoadError& e) {
      status = 1;
      std::fprintf(stderr, "%s\n", e.what());
      if (json) all.push_back({{"file", f}, {"error", e.what()}});
    }
  }
  if (json) std::cout << all.dump(2) << "\n";
  return status;
}

}  // namespace embody::tool
