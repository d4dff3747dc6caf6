// Scores classifier results against hand-made labels exactly as
// ../shared/tools/score_classification.py does (same slots, same counting, same summary line).
#pragma once

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include <embody/avatar/humanoid.hpp>

namespace embody::test {

struct AvatarLabel {
  std::string stem;
  std::string file;
  bool humanoid = false;
  std::map<std::string, int> node_index;  // slot name -> glTF node index
  std::set<std::string> uncertain;
  bool names_mirrored = false;
};

// Every *.json label of a folder, sorted by name (as the scorer walks them).
inline std::vector<AvatarLabel> load_labels(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<AvatarLabel> out;
  for (const auto& p : files) {
    std::ifstream in(p);
    nlohmann::json j = nlohmann::json::parse(in);
    AvatarLabel l;
    l.stem = p.stem().string();
    l.file = j.value("file", "");
    l.humanoid = j.value("humanoid", false);
    if (j.contains("node_index"))
      for (auto& [k, v] : j["node_index"].items()) l.node_index[k] = v.get<int>();
    if (j.contains("uncertain"))
      for (auto& u : j["uncertain"]) l.uncertain.insert(u.get<std::string>());
    l.names_mirrored = j.value("names_mirrored", false);
    out.push_back(std::move(l));
  }
  return out;
}

// The scorer's stem: a folder's scene.gltf is named after the folder.
inline std::string label_stem(const std::filesystem::path& file) {
  std::string base = file.filename().string();
  if (base == "scene.gltf" || base == "scene.glb") return file.parent_path().filename().string();
  return file.stem().string();
}

struct Score {
  int rigs = 0, rigs_ok = 0, body = 0, body_ok = 0, fingers = 0, fingers_ok = 0, fp = 0, swaps = 0;
  int verdict_wrong = 0, missing = 0, files = 0;
  std::vector<std::string> rows;  // "stem: what is wrong"

  double rig_pct() const { return 100.0 * rigs_ok / std::max(1, rigs); }
  double body_pct() const { return 100.0 * body_ok / std::max(1, body); }
  double finger_pct() const { return 100.0 * fingers_ok / std::max(1, fingers); }
  double all_pct() const { return 100.0 * (body_ok + fingers_ok) / std::max(1, body + fingers); }
  // The scorer's summary line, character for character.
  std::string summary() const {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "rigs fully right %d/%d (%.1f%%), body slots %.1f%% of %d, fingers %.1f%% of %d, side swaps %d, "
                  "wrong verdicts %d, not in output %d",
                  rigs_ok, rigs, rig_pct(), body_pct(), body, finger_pct(), fingers, swaps, verdict_wrong, missing);
    return buf;
  }
};

inline const std::vector<std::string>& required_slots() {
  static const std::vector<std::string> v = {"hips", "spine", "head", "leftUpperArm", "leftLowerArm", "leftHand",
                                             "rightUpperArm", "rightLowerArm", "rightHand", "leftUpperLeg",
                                             "leftLowerLeg", "leftFoot", "rightUpperLeg", "rightLowerLeg",
                                             "rightFoot"};
  return v;
}

inline std::string other_side(const std::string& slot) {
  if (slot.rfind("left", 0) == 0) return "right" + slot.substr(4);
  if (slot.rfind("right", 0) == 0) return "left" + slot.substr(5);
  return "";
}

// `results`: stem -> map. Slots are scored in the scorer's order (body, then fingers).
inline Score score(const std::vector<AvatarLabel>& labels, const std::map<std::string, HumanoidMap>& results) {
  Score t;
  std::vector<std::string> body = {"hips", "spine", "chest", "neck", "head"};
  for (const char* s : {"left", "right"})
    for (const char* p : {"Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes"})
      body.push_back(std::string(s) + p);
  std::vector<std::string> fingers;
  for (const char* s : {"left", "right"})
    for (const char* f : {"Thumb", "Index", "Middle", "Ring", "Little"}) fingers.push_back(std::string(s) + f);
  std::set<std::string> finger_set(fingers.begin(), fingers.end());
  std::vector<std::string> all = body;
  all.insert(all.end(), fingers.begin(), fingers.end());

  for (const auto& lab : labels) {
    ++t.files;
    auto it = results.find(lab.stem);
    if (it == results.end()) {
      ++t.missing;
      t.rows.push_back(lab.stem + ": NOT IN OUTPUT");
      continue;
    }
    const HumanoidMap& r = it->second;
    if (r.humanoid != lab.humanoid) {
      ++t.verdict_wrong;
      t.rows.push_back(lab.stem + ": verdict " + (r.humanoid ? "True" : "False") + " expected " +
                       (lab.humanoid ? "True" : "False") + " (" + r.reason + ")");
      if (lab.humanoid) {
        ++t.rigs;
        for (const auto& [slot, node] : lab.node_index) {
          if (lab.uncertain.count(slot)) continue;
          ++(finger_set.count(slot) ? t.fingers : t.body);
        }
      }
      continue;
    }
    if (!lab.humanoid) continue;
    ++t.rigs;
    auto got = [&](const std::string& slot) -> int {
      auto s = slot_from_name(slot);
      return s ? r.node(*s) : -1;
    };
    auto want = [&](const std::string& slot) -> int {
      auto w = lab.node_index.find(slot);
      return w == lab.node_index.end() ? -1 : w->second;
    };
    std::string bad;
    for (const auto& slot : all) {
      if (lab.uncertain.count(slot)) continue;
      bool finger = finger_set.count(slot) > 0;
      int& total = finger ? t.fingers : t.body;
      int& ok = finger ? t.fingers_ok : t.body_ok;
      if (lab.node_index.count(slot)) {
        ++total;
        if (got(slot) == want(slot)) {
          ++ok;
        } else {
          bad += (bad.empty() ? "" : ", ") + slot;
          std::string o = other_side(slot);
          if (!o.empty() && got(slot) >= 0 && got(slot) == want(o)) ++t.swaps;
        }
      } else if (got(slot) >= 0) {
        ++t.fp;
        ++total;
        bad += (bad.empty() ? "" : ", ") + slot + "(extra)";
      }
    }
    bool rig_ok = true;
    for (const auto& s : required_slots())
      if (!lab.uncertain.count(s) && lab.node_index.count(s) && got(s) != want(s)) rig_ok = false;
    t.rigs_ok += rig_ok;
    if (!bad.empty()) t.rows.push_back(lab.stem + ": wrong: " + bad);
  }
  return t;
}

}  // namespace embody::test
