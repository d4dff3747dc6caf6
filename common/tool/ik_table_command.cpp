// `embody-avatar ik-table --motions PATH... --avatars PATH... [--json]`: every clip drives every
// avatar through the calibration a client would do (ik-eval --avatar for each pair); one row per
// avatar and clip, then one per avatar over all its clips, then how many pairs meet the targets.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <embody/avatar/avatar_files.hpp>
#include <embody/avatar/gltf_loader.hpp>
#include <embody/eval/bvh.hpp>
#include <embody/eval/ik_eval.hpp>
#include <embody/recognize/classifier.hpp>
#include "commands.hpp"

namespace embody::tool {

namespace {

namespace fs = std::filesystem;

int usage_error(const std::string& what) {
  std::fprintf(stderr, "embody-avatar ik-table: %s\nusage: embody-avatar ik-table --motions FILE_OR_DIR... --avatars FILE_OR_DIR... [--json]\n",
               what.c_str());
  return 2;
}

struct Options {
  std::vector<fs::path> motions, avatars;
  bool json = false;
};

// A folder stands for its .bvh files (motions) or its avatar files (avatars).
void add_paths(const std::string& arg, bool motion, std::vector<fs::path>& out) {
  if (!fs::is_directory(arg)) {
    out.emplace_back(arg);
    return;
  }
  if (!motion) {
    for (const auto& f : avatar_files(arg)) out.push_back(f);
    return;
  }
  std::vector<fs::path> clips;
  for (const auto& e : fs::directory_iterator(arg))
    if (e.path().extension() == ".bvh") clips.push_back(e.path());
  std::sort(clips.begin(), clips.end());
  out.insert(out.end(), clips.begin(), clips.end());
}

int parse_options(const Args& args, Options& o) {
  std::vector<fs::path>* into = nullptr;
  for (const std::string& a : args) {
    if (a == "--motions") into = &o.motions;
    else if (a == "--avatars") into = &o.avatars;
    else if (a == "--json") o.json = true;
    else if (a.rfind("--", 0) == 0) return usage_error("unknown option '" + a + "'");
    else if (!into) return usage_error("'" + a + "' follows no --motions or --avatars");
    else add_paths(a, into == &o.motions, *into);
  }
  if (o.motions.empty()) return usage_error("no motion clips (--motions)");
  if (o.avatars.empty()) return usage_error("no avatars (--avatars)");
  return 0;
}

struct Clip {
  std::string name;
  BvhClip clip;
  Skeleton skeleton;
  HumanoidMap map;
};

struct Row {
  std::string avatar, clip;
  IkEvalResult r;
};

void print_row(const std::string& avatar, const std::string& clip, const IkEvalResult& r) {
  std::printf("%-44.44s %-28.28s %6.2f %6.2f %6.1f%% %6.1f%% %6.2f  %4.2f-%4.2f  %4.2f %6zu  %s\n", avatar.c_str(), clip.c_str(),
              r.avatar_hand_cm, r.avatar_hand_max_cm, 100.0 * r.avatar_hand_within_1cm, 100.0 * r.avatar_reachable_fraction,
              r.avatar_head_max_cm, r.avatar_stretch_min, r.avatar_stretch_max, r.avatar_arm_fit[0], r.avatar_limit_violations,
              meets_avatar_targets(r) ? "ok" : "MISSES");
}

// Per avatar over its clips: mean hand error, worst of the rest.
IkEvalResult combine(const std::vector<const IkEvalResult*>& rs) {
  IkEvalResult c = *rs.front();
  c.avatar_hand_cm = 0;
  for (const IkEvalResult* r : rs) {
    c.avatar_hand_cm += r->avatar_hand_cm / rs.size();
    c.avatar_hand_max_cm = std::max(c.avatar_hand_max_cm, r->avatar_hand_max_cm);
    c.avatar_hand_within_1cm = std::min(c.avatar_hand_within_1cm, r->avatar_hand_within_1cm);
    c.avatar_reachable_fraction = std::min(c.avatar_reachable_fraction, r->avatar_reachable_fraction);
    c.avatar_head_max_cm = std::max(c.avatar_head_max_cm, r->avatar_head_max_cm);
    c.avatar_stretch_min = std::min(c.avatar_stretch_min, r->avatar_stretch_min);
    c.avatar_stretch_max = std::max(c.avatar_stretch_max, r->avatar_stretch_max);
    if (r != rs.front()) c.avatar_limit_violations += r->avatar_limit_violations;
  }
  return c;
}

nlohmann::json row_json(const Row& row) {
  const IkEvalResult& r = row.r;
  return {{"avatar", row.avatar},
          {"clip", row.clip},
          {"hand_error_cm", r.avatar_hand_cm},
          {"hand_max_cm", r.avatar_hand_max_cm},
          {"hand_within_1cm_fraction", r.avatar_hand_within_1cm},
          {"hand_reachable_fraction", r.avatar_reachable_fraction},
          {"hand_reachable_max_cm", r.avatar_hand_reachable_max_cm},
          {"head_error_max_cm", r.avatar_head_max_cm},
          {"arm_fit", {r.avatar_arm_fit[0], r.avatar_arm_fit[1]}},
          {"arm_stretch_min", r.avatar_stretch_min},
          {"arm_stretch_max", r.avatar_stretch_max},
          {"joint_limit_violations", r.avatar_limit_violations},
          {"meets_targets", meets_avatar_targets(r)}};
}

bool load_clips(const Options& o, std::vector<Clip>& clips) {
  for (const auto& path : o.motions) {
    BvhResult bvh = load_bvh(path.string());
    if (!bvh.clip) {
      std::fprintf(stderr, "embody-avatar ik-table: %s\n", bvh.error.c_str());
      return false;
    }
    Clip c{path.filename().string(), std::move(*bvh.clip), {}, {}};
    c.skeleton = c.clip.skeleton();
    c.map = classify(c.skeleton);
    if (!c.map.humanoid) {
      std::fprintf(stderr, "embody-avatar ik-table: %s: the clip's skeleton is no humanoid: %s\n", path.c_str(), c.map.reason.c_str());
      return false;
    }
    clips.push_back(std::move(c));
  }
  return true;
}

// The name an avatar is listed by: its file, or its folder for a scene.gltf.
std::string avatar_name(const fs::path& p) {
  const std::string f = p.filename().string();
  return (f == "scene.gltf" || f == "scene.glb") ? p.parent_path().filename().string() : f;
}

}  // namespace

int ik_table_command(const Args& args) {
  Options o;
  if (int status = parse_options(args, o)) return status;
  std::vector<Clip> clips;
  if (!load_clips(o, clips)) return 1;
  if (!o.json)
    std::printf("%-44s %-28s %6s %6s %7s %7s %6s  %9s  %4s %6s\n", "avatar", "clip", "hand", "max", "<=1cm", "reach", "head",
                "stretch", "fit", "limits");
  std::vector<Row> rows;
  size_t pairs = 0, met = 0, skipped = 0;
  for (const auto& path : o.avatars) {
    Skeleton avatar;
    try {
      avatar = load_skeleton(path.string());
    } catch (const AvatarLoadError& e) {
      std::fprintf(stderr, "embody-avatar ik-table: skipped: %s\n", e.what());
      ++skipped;
      continue;
    }
    HumanoidMap map = classify(avatar);
    if (!map.humanoid) {
      ++skipped;  // a quadruped or a hand: no row, said once at the end
      continue;
    }
    std::vector<const IkEvalResult*> mine;
    const size_t first = rows.size();
    for (const Clip& c : clips) {
      IkEvalOptions opt;
      opt.avatar = &avatar;
      opt.avatar_map = &map;
      IkEvalResult r = evaluate_ik(c.clip, c.skeleton, c.map, opt);
      if (!r.ok) {
        std::fprintf(stderr, "embody-avatar ik-table: %s on %s: %s\n", path.c_str(), c.name.c_str(), r.error.c_str());
        continue;
      }
      ++pairs;
      met += meets_avatar_targets(r);
      rows.push_back({avatar_name(path), c.name, r});
      if (!o.json) print_row(rows.back().avatar, c.name, r);
    }
    for (size_t k = first; k < rows.size(); ++k) mine.push_back(&rows[k].r);
    if (!o.json && mine.size() > 1) print_row(avatar_name(path), "(all clips)", combine(mine));
  }
  if (o.json) {
    nlohmann::json j = {{"pairs", pairs}, {"meet_targets", met}, {"skipped_avatars", skipped}, {"rows", nlohmann::json::array()}};
    for (const Row& row : rows) j["rows"].push_back(row_json(row));
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("%zu of %zu avatar-clip pairs meet the targets (hands within 1 cm on >= 99%% of frames, head within 1 cm,\n"
                "no elbow or knee bent the wrong way past %.0f degrees, stretch within %.2f..%.2f); %zu files not humanoids or unreadable\n",
                met, pairs, kJointLimitToleranceDeg, kArmStretchMin, kArmStretchMax, skipped);
  }
  return 0;
}

}  // namespace embody::tool
