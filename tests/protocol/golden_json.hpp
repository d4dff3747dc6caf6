// JSON forms of frames for the golden vectors (protocol/golden/vectors.json), shared by the
// generator (make_golden.cpp) and the C++ check (golden_test.cpp). The browser test reads the
// same names: snake_case fields, vectors as [x, y, z], quaternions as [x, y, z, w].
#pragma once

#include <cstdio>
#include <nlohmann/json.hpp>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/snapshot_frame.hpp>

namespace embody::protocol::golden {

using json = nlohmann::ordered_json;

inline std::string to_hex(std::span<const uint8_t> bytes) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  s.reserve(bytes.size() * 2);
  for (uint8_t b : bytes) {
    s += digits[b >> 4];
    s += digits[b & 15];
  }
  return s;
}

inline std::vector<uint8_t> from_hex(const std::string& s) {
  if (s.size() % 2) throw std::runtime_error("odd hex length");
  std::vector<uint8_t> out(s.size() / 2);
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<uint8_t>(std::stoul(s.substr(2 * i, 2), nullptr, 16));
  return out;
}

// Floats go out as the double of the float, which JSON and JS keep exactly.
inline json vec3(const Vec3& v) { return json::array({double(v.x), double(v.y), double(v.z)}); }
inline json quat(const Quat& q) {
  return json::array({double(q.x), double(q.y), double(q.z), double(q.w)});
}
inline Vec3 vec3(const json& j) {
  return {j.at(0).get<float>(), j.at(1).get<float>(), j.at(2).get<float>()};
}
inline Quat quat(const json& j) {
  return {j.at(0).get<float>(), j.at(1).get<float>(), j.at(2).get<float>(), j.at(3).get<float>()};
}

inline json buttons(const Buttons& b) {
  return json{{"left_grip", b.left_grip},
              {"left_trigger", b.left_trigger},
              {"right_grip", b.right_grip},
              {"right_trigger", b.right_trigger}};
}
inline Buttons buttons(const json& j) {
  return {j.at("left_grip").get<uint8_t>(), j.at("left_trigger").get<uint8_t>(),
          j.at("right_grip").get<uint8_t>(), j.at("right_trigger").get<uint8_t>()};
}

inline json tracked(const DevicePose& t) {
  return json{{"position", vec3(t.position)}, {"rotation", quat(t.rotation)}};
}
inline DevicePose tracked(const json& j) {
  return {vec3(j.at("position")), quat(j.at("rotation"))};
}

// A hands block as the JS codec gives it: {flags, left: [[base, tip, spread] x 5], right}. The
// version byte is not part of it (always 1 in a valid block).
inline json hand(const HandCurls& h) {
  json out = json::array();
  for (const FingerCurl& f : h) out.push_back(json::array({f.base, f.tip, f.spread}));
  return out;
}
inline HandCurls hand(const json& j) {
  HandCurls h;
  for (size_t i = 0; i < h.size(); ++i)
    h[i] = {j.at(i).at(0).get<uint8_t>(), j.at(i).at(1).get<uint8_t>(), j.at(i).at(2).get<int8_t>()};
  return h;
}
inline json hands(const HandsBlock& b) {
  return json{{"flags", b.flags}, {"left", hand(b.left)}, {"right", hand(b.right)}};
}
inline HandsBlock hands(const json& j) {
  HandsBlock b;
  b.flags = j.at("flags").get<uint8_t>();
  b.left = hand(j.at("left"));
  b.right = hand(j.at("right"));
  return b;
}

// "hands" only when the frame has a hands block: the vectors of frames without one read as before.
inline json pose(const PoseFrame& p) {
  json out{{"flags", p.flags},
           {"seq", p.seq},
           {"client_time_ms", p.client_time_ms},
           {"head", tracked(p.head)},
           {"left", tracked(p.left)},
           {"right", tracked(p.right)},
           {"buttons", buttons(p.buttons)}};
  if (p.hands) out["hands"] = hands(*p.hands);
  return out;
}
inline PoseFrame pose(const json& j) {
  PoseFrame p;
  p.flags = j.at("flags").get<uint8_t>();
  p.seq = j.at("seq").get<uint16_t>();
  p.client_time_ms = j.at("client_time_ms").get<uint32_t>();
  p.head = tracked(j.at("head"));
  p.left = tracked(j.at("left"));
  p.right = tracked(j.at("right"));
  p.buttons = buttons(j.at("buttons"));
  if (j.contains("hands")) p.hands = hands(j.at("hands"));
  return p;
}

inline json entry(const SnapshotEntry& e) {
  json bones = json::array();
  for (size_t i = 0; i < e.bone_count; ++i) bones.push_back(quat(e.bones[i]));
  json out{{"id", e.id},
              {"ack_seq", e.ack_seq},
              {"flags", e.flags},
              {"root_position", vec3(e.root_position)},
              {"root_rotation", quat(e.root_rotation)},
              {"scale", double(e.scale)},
              {"hips_translation", vec3(e.hips_translation)},
              {"bones", bones},
              {"buttons", buttons(e.buttons)}};
  if (!e.extended()) return out;
  out["arm_stretch"] = json::array({double(e.arm_stretch[0]), double(e.arm_stretch[1])});
  out["hands"] = hands(e.hands);
  return out;
}
inline SnapshotEntry entry(const json& j) {
  SnapshotEntry e;
  e.id = j.at("id").get<uint32_t>();
  e.ack_seq = j.at("ack_seq").get<uint16_t>();
  e.flags = j.at("flags").get<uint8_t>();
  e.root_position = vec3(j.at("root_position"));
  e.root_rotation = quat(j.at("root_rotation"));
  e.scale = j.at("scale").get<float>();
  e.hips_translation = vec3(j.at("hips_translation"));
  const auto& bones = j.at("bones");
  e.bone_count = static_cast<uint8_t>(bones.size());
  for (size_t i = 0; i < bones.size(); ++i) e.bones[i] = quat(bones[i]);
  e.buttons = buttons(j.at("buttons"));
  if (j.contains("hands")) {
    e.flags |= entry_extended;  // as the JS encoder does for an entry with hands
    e.hands = hands(j.at("hands"));
    if (j.contains("arm_stretch"))
      e.arm_stretch = {j.at("arm_stretch").at(0).get<float>(), j.at("arm_stretch").at(1).get<float>()};
  }
  return e;
}

inline json snapshot(const Snapshot& s) {
  json entries = json::array();
  for (const auto& e : s.entries) entries.push_back(entry(e));
  return json{{"tick", s.tick}, {"entries", entries}};
}
inline Snapshot snapshot(const json& j) {
  Snapshot s;
  s.tick = j.at("tick").get<uint32_t>();
  for (const auto& e : j.at("entries")) s.entries.push_back(entry(e));
  return s;
}

}  // namespace embody::protocol::golden
