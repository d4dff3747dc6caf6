// `embody-avatar ik-eval --bvh FILE [--avatar FILE] [--solver full|baseline] [--json]
//  [--dump FILE] [--units M] [--per-joint]`: IK from three trackers measured against motion capture.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "bvh.hpp"
#include "classifier.hpp"
#include "commands.hpp"
#include "gltf_loader.hpp"
#include "ik_eval.hpp"

namespace embody::tool {

namespace {

int usage_error(const char* what) {
  std::fprintf(stderr, "embody-avatar ik-eval: %s\n"
                       "usage: embody-avatar ik-eval --bvh FILE [--avatar FILE] [--solver full|baseline] [--json]\n"
                       "                             [--dump FILE] [--units METRES_PER_UNIT] [--per-joint]\n", what);
  return 2;
}

}  // namespace

int ik_eval_command(const Args& args) {
  std::string bvh_path, avatar_path, dump_path;
  Solver solver = Solver::full;
  bool json = false, per_joint = false;
  float units = kCmuBvhUnit;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    std::string v;
    if (a == "--bvh") {
      if (!value(bvh_path)) return usage_error("--bvh needs a file");
    } else if (a == "--avatar") {
      if (!value(avatar_path)) return usage_error("--avatar needs a file");
    } else if (a == "--dump") {
      if (!value(dump_path)) return usage_error("--dump needs a file");
    } else if (a == "--solver") {
      if (!value(v)) return usage_error("--solver needs full or baseline");
      if (v == "full") solver = Solver::full;
      else if (v == "baseline") solver = Solver::baseline;
      else return usage_error("--solver must be full or baseline");
    } else if (a == "--units") {
      if (!value(v)) return usage_error("--units needs a number");
      char* end = nullptr;
      units = std::strtof(v.c_str(), &end);
      if (end == v.c_str() || *end || !(units > 0.0f)) return usage_error("--units must be a positive number");
    } else if (a == "--json") {
      json = true;
    } else if (a == "--per-joint") {
      per_joint = true;
    } else {
      return usage_error(("unknown option '" + a + "'").c_str());
    }
  }
  if (bvh_path.empty()) return usage_error("--bvh is required");

  BvhResult bvh = load_bvh(bvh_path, units);
  if (!bvh.clip) {
    std::fprintf(stderr, "embody-avatar ik-eval: %s\n", bvh.error.c_str());
    return 1;
  }
  Skeleton skeleton = bvh.clip->skeleton();
  skeleton.source = bvh_path;
  HumanoidMap map = classify(skeleton, Strategy::full);
  if (!map.humanoid) {
    std::fprintf(stderr, "embody-avatar ik-eval: %s: the clip's skeleton is not recognised as a humanoid: %s\n",
                 bvh_path.c_str(), map.reason.c_str());
    return 1;
  }
  IkEvalOptions options;
  options.solver = solver;
  Skeleton avatar;
  HumanoidMap avatar_map;
  if (!avatar_path.empty()) {
    try {
      avatar = load_skeleton(avatar_path);
    } catch (const AvatarLoadError& e) {
      std::fprintf(stderr, "embody-avatar ik-eval: %s\n", e.what());
      return 1;
    }
    avatar_map = classify(avatar, Strategy::full);
    if (!avatar_map.humanoid) {
      std::fprintf(stderr, "embody-avatar ik-eval: %s: not a humanoid: %s\n", avatar_path.c_str(), avatar_map.reason.c_str());
      return 1;
    }
    options.avatar = &avatar;
    options.avatar_map = &avatar_map;
  }
  std::ofstream dump;
  if (!dump_path.empty()) {
    dump.open(dump_path, std::ios::binary);
    if (!dump) {
      std::fprintf(stderr, "embody-avatar ik-eval: cannot write %s\n", dump_path.c_str());
      return 1;
    }
    options.dump = &dump;
  }
  IkEvalResult r = evaluate_ik(*bvh.clip, skeleton, map, options);
  if (!r.ok) {
    std::fprintf(stderr, "embody-avatar ik-eval: %s: %s\n", bvh_path.c_str(), r.error.c_str());
    return 1;
  }
  const char* solver_name = solver == Solver::full ? "full" : "baseline";
  if (json) {
    nlohmann::json j = {{"bvh", bvh_path},
                        {"solver", solver_name},
                        {"frames", r.frames},
                        {"skipped_frames", r.skipped},
                        {"frame_time", bvh.clip->frame_time},
                        {"units", units},
                        {"floor_m", r.floor},
                        {"mpjpe_cm", r.mpjpe_cm},
                        {"mpjpe_upper_cm", r.upper_cm},
                        {"mpjpe_lower_cm", r.lower_cm},
                        {"mpjpe_hands_cm", r.hands_cm},
                        {"hands_reachable_cm", r.hands_reachable_cm},
                        {"hands_reachable_max_cm", r.hands_reachable_max_cm},
                        {"hands_reachable_fraction", r.reachable_fraction},
                        {"mpjre_deg", r.mpjre_deg},
                        {"mpjve_cm_s", r.mpjve_cms},
                        {"jitter", r.jitter},
                        {"clip_jitter", r.clip_jitter},
                        {"jitter_ratio", r.jitter_ratio},
                        {"solve_us_mean", r.solve_us_mean},
                        {"solve_us_median", r.solve_us_median}};
    nlohmann::json per = nlohmann::json::object();
    for (const auto& [name, e] : r.per_joint_cm) per[name] = e;
    j["per_joint_cm"] = per;
    if (per_joint) {
      nlohmann::json bias = nlohmann::json::object();
      for (size_t k = 0; k < r.per_joint_cm.size(); ++k) {
        const vec3 b = r.per_joint_bias_cm[k];
        bias[r.per_joint_cm[k].first] = {b.x, b.y, b.z};
      }
      j["per_joint_bias_cm"] = bias;  // [right, up, forward] in the clip's heading frame
    }
    if (r.avatar) {
      j["avatar"] = {{"file", avatar_path},
                     {"hand_error_cm", r.avatar_hand_cm},
                     {"hand_reachable_error_cm", r.avatar_hand_reachable_cm},
                     {"hand_reachable_fraction", r.avatar_reachable_fraction},
                     {"bone_length_drift", r.avatar_bone_drift}};
    }
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("%s  solver %s  %zu frames (%zu leading dropped), floor %.3f m\n", bvh_path.c_str(), solver_name, r.frames,
                r.skipped, r.floor);
    std::printf("  MPJPE %.2f cm (upper %.2f, lower %.2f, hands %.2f; reachable hands %.2f, max %.2f, %.0f%% of hand-frames)\n",
                r.mpjpe_cm, r.upper_cm, r.lower_cm, r.hands_cm, r.hands_reachable_cm, r.hands_reachable_max_cm,
                100.0 * r.reachable_fraction);
    std::printf("  MPJRE %.1f deg  MPJVE %.1f cm/s  jitter %.0f m/s^3 (clip %.0f, ratio %.2f)  solve %.2f us median, %.2f mean\n",
                r.mpjre_deg, r.mpjve_cms, r.jitter, r.clip_jitter, r.jitter_ratio, r.solve_us_median, r.solve_us_mean);
    if (r.avatar)
      std::printf("  avatar %s: hand error %.2f cm (reachable %.2f cm, %.0f%%), bone length drift %.2e\n", avatar_path.c_str(),
                  r.avatar_hand_cm, r.avatar_hand_reachable_cm, 100.0 * r.avatar_reachable_fraction, r.avatar_bone_drift);
    if (per_joint) {
      // Mean error per joint, and its systematic part: the mean signed offset (solved - clip) in
      // the clip's heading frame (right, up, forward).
      std::printf("  %-18s %8s %8s %8s %8s\n", "joint", "mean cm", "right", "up", "forward");
      for (size_t k = 0; k < r.per_joint_cm.size(); ++k) {
        const vec3 b = r.per_joint_bias_cm[k];
        std::printf("  %-18s %8.2f %8.2f %8.2f %8.2f\n", r.per_joint_cm[k].first.c_str(), r.per_joint_cm[k].second, b.x, b.y, b.z);
      }
    }
  }
  return 0;
}

}  // namespace embody::tool
