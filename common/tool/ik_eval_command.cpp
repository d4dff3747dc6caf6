// `embody-avatar ik-eval --bvh FILE [--avatar FILE] [--solver full|baseline] [--json]
//  [--dump FILE] [--units M] [--per-joint]`: IK from three trackers measured against motion capture.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include <embody/eval/bvh.hpp>
#include <embody/recognize/classifier.hpp>
#include "commands.hpp"
#include <embody/avatar/gltf_loader.hpp>
#include <embody/eval/ik_eval.hpp>

namespace embody::tool {

namespace {

int usage_error(const char* what) {
  std::fprintf(stderr, "embody-avatar ik-eval: %s\n"
                       "usage: embody-avatar ik-eval --bvh FILE [--avatar FILE] [--solver full|baseline] [--json]\n"
                       "                             [--dump FILE] [--units METRES_PER_UNIT] [--per-joint]\n", what);
  return 2;
}

// Reports a failure to read an input: exit status 1.
int input_error(const std::string& what) {
  std::fprintf(stderr, "embody-avatar ik-eval: %s\n", what.c_str());
  return 1;
}

struct Options {
  std::string bvh_path, avatar_path, dump_path;
  Solver solver = Solver::full;
  bool json = false, per_joint = false;
  float units = kCmuBvhUnit;
};

// One option with its value (args[i + 1], consumed); 0 when it was read, else the exit status.
int read_valued_option(const Args& args, size_t& i, Options& o) {
  const std::string& a = args[i];
  std::string v;
  const bool has_value = i + 1 < args.size();
  if (has_value) v = args[++i];
  if (a == "--bvh" || a == "--avatar" || a == "--dump") {
    if (!has_value) return usage_error((a + " needs a file").c_str());
    (a == "--bvh" ? o.bvh_path : a == "--avatar" ? o.avatar_path : o.dump_path) = v;
  } else if (a == "--solver") {
    if (!has_value) return usage_error("--solver needs full or baseline");
    if (v == "full") o.solver = Solver::full;
    else if (v == "baseline") o.solver = Solver::baseline;
    else return usage_error("--solver must be full or baseline");
  } else {  // --units
    if (!has_value) return usage_error("--units needs a number");
    char* end = nullptr;
    o.units = std::strtof(v.c_str(), &end);
    if (end == v.c_str() || *end || !(o.units > 0.0f)) return usage_error("--units must be a positive number");
  }
  return 0;
}

// 0 when the options are usable, else the exit status (2: a usage error, reported).
int parse_options(const Args& args, Options& o) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--bvh" || a == "--avatar" || a == "--dump" || a == "--solver" || a == "--units") {
      if (int status = read_valued_option(args, i, o)) return status;
    } else if (a == "--json") {
      o.json = true;
    } else if (a == "--per-joint") {
      o.per_joint = true;
    } else {
      return usage_error(("unknown option '" + a + "'").c_str());
    }
  }
  if (o.bvh_path.empty()) return usage_error("--bvh is required");
  return 0;
}

// The avatar to retarget onto, loaded and recognised; 0 when it is, else the exit status.
int load_avatar(const std::string& path, Skeleton& avatar, HumanoidMap& map) {
  try {
    avatar = load_skeleton(path);
  } catch (const AvatarLoadError& e) {
    return input_error(e.what());
  }
  map = classify(avatar);
  if (!map.humanoid) return input_error(path + ": not a humanoid: " + map.reason);
  return 0;
}

void print_json(const Options& o, const BvhClip& clip, const IkEvalResult& r) {
  nlohmann::json j = {{"bvh", o.bvh_path},
                      {"solver", o.solver == Solver::full ? "full" : "baseline"},
                      {"frames", r.frames},
                      {"skipped_frames", r.skipped},
                      {"frame_time", clip.frame_time},
                      {"units", o.units},
                      {"floor_m", r.floor},
                      {"calibration", {{"height", r.calibration.height}, {"arm_span", r.calibration.arm_span}}},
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
                      {"solve_us_median", r.solve_us_median},
                      {"arm_stretch_max", r.stretch_max},
                      {"foot_skate_cm_s", r.foot_skate_cms},
                      {"clip_foot_skate_cm_s", r.clip_foot_skate_cms}};
  nlohmann::json per = nlohmann::json::object();
  for (const auto& [name, e] : r.per_joint_cm) per[name] = e;
  j["per_joint_cm"] = per;
  if (o.per_joint) {
    nlohmann::json bias = nlohmann::json::object();
    for (size_t k = 0; k < r.per_joint_cm.size(); ++k) {
      const vec3 b = r.per_joint_bias_cm[k];
      bias[r.per_joint_cm[k].first] = {b.x, b.y, b.z};
    }
    j["per_joint_bias_cm"] = bias;  // [right, up, forward] in the clip's heading frame
  }
  if (r.avatar) {
    j["avatar"] = {{"file", o.avatar_path},
                   {"hand_error_cm", r.avatar_hand_cm},
                   {"hand_reachable_error_cm", r.avatar_hand_reachable_cm},
                   {"hand_reachable_fraction", r.avatar_reachable_fraction},
                   {"hand_max_cm", r.avatar_hand_max_cm},
                   {"hand_reachable_max_cm", r.avatar_hand_reachable_max_cm},
                   {"hand_within_1cm_fraction", r.avatar_hand_within_1cm},
                   {"head_error_cm", r.avatar_head_cm},
                   {"head_error_max_cm", r.avatar_head_max_cm},
                   {"arm_fit", {r.avatar_arm_fit[0], r.avatar_arm_fit[1]}},
                   {"arm_stretch_min", r.avatar_stretch_min},
                   {"arm_stretch_max", r.avatar_stretch_max},
                   {"joint_limit_violations", r.avatar_limit_violations},
                   {"worst_wrong_bend_deg", r.avatar_worst_bend_deg},
                   {"bone_length_drift", r.avatar_bone_drift}};
  }
  std::cout << j.dump(2) << "\n";
}

void print_text(const Options& o, const IkEvalResult& r) {
  std::printf("%s  solver %s  %zu frames (%zu leading dropped), floor %.3f m\n", o.bvh_path.c_str(),
              o.solver == Solver::full ? "full" : "baseline", r.frames, r.skipped, r.floor);
  std::printf("  MPJPE %.2f cm (upper %.2f, lower %.2f, hands %.2f; reachable hands %.2f, max %.2f, %.0f%% of hand-frames)\n",
              r.mpjpe_cm, r.upper_cm, r.lower_cm, r.hands_cm, r.hands_reachable_cm, r.hands_reachable_max_cm,
              100.0 * r.reachable_fraction);
  std::printf("  MPJRE %.1f deg  MPJVE %.1f cm/s  jitter %.0f m/s^3 (clip %.0f, ratio %.2f)  solve %.2f us median, %.2f mean\n",
              r.mpjre_deg, r.mpjve_cms, r.jitter, r.clip_jitter, r.jitter_ratio, r.solve_us_median, r.solve_us_mean);
  if (r.avatar)
    std::printf("  avatar %s: hand error %.2f cm (reachable %.2f cm, %.0f%%), bone length drift %.2e\n", o.avatar_path.c_str(),
                r.avatar_hand_cm, r.avatar_hand_reachable_cm, 100.0 * r.avatar_reachable_fraction, r.avatar_bone_drift);
  if (o.per_joint) {
    // Mean error per joint, and its systematic part: the mean signed offset (solved - clip) in
    // the clip's heading frame (right, up, forward).
    std::printf("  %-18s %8s %8s %8s %8s\n", "joint", "mean cm", "right", "up", "forward");
    for (size_t k = 0; k < r.per_joint_cm.size(); ++k) {
      const vec3 b = r.per_joint_bias_cm[k];
      std::printf("  %-18s %8.2f %8.2f %8.2f %8.2f\n", r.per_joint_cm[k].first.c_str(), r.per_joint_cm[k].second, b.x, b.y, b.z);
    }
  }
}

}  // namespace

int ik_eval_command(const Args& args) {
  // 1. Options.
  Options o;
  if (int status = parse_options(args, o)) return status;

  // 2. The clip, and its skeleton recognised as a humanoid.
  BvhResult bvh = load_bvh(o.bvh_path, o.units);
  if (!bvh.clip) return input_error(bvh.error);
  Skeleton skeleton = bvh.clip->skeleton();
  skeleton.source = o.bvh_path;
  HumanoidMap map = classify(skeleton);
  if (!map.humanoid)
    return input_error(o.bvh_path + ": the clip's skeleton is not recognised as a humanoid: " + map.reason);

  // 3. The avatar to retarget onto and the dump file, when asked for.
  IkEvalOptions options;
  options.solver = o.solver;
  Skeleton avatar;
  HumanoidMap avatar_map;
  if (!o.avatar_path.empty()) {
    if (int status = load_avatar(o.avatar_path, avatar, avatar_map)) return status;
    options.avatar = &avatar;
    options.avatar_map = &avatar_map;
  }
  std::ofstream dump;
  if (!o.dump_path.empty()) {
    dump.open(o.dump_path, std::ios::binary);
    if (!dump) return input_error("cannot write " + o.dump_path);
    options.dump = &dump;
  }

  // 4. The evaluation, reported.
  IkEvalResult r = evaluate_ik(*bvh.clip, skeleton, map, options);
  if (!r.ok) return input_error(o.bvh_path + ": " + r.error);
  if (o.json) print_json(o, *bvh.clip, r);
  else print_text(o, r);
  return 0;
}

}  // namespace embody::tool
