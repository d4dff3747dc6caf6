// Messages the server tests send: a hello for the default avatar and a standing pose (head at eye
// height, hands in front), so that every test file speaks the same protocol v1 without its own copy.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include <embody/protocol/pose_frame.hpp>

namespace embody::test {

inline std::string hello(const std::string& name, const std::string& room) {
  return nlohmann::json{{"type", "hello"}, {"protocol", 1}, {"name", name}, {"room", room}, {"avatar", "embody_mixamo_t"}}
      .dump();
}

// The same hello asking for `features` (null: none) and, when not empty, carrying `token`.
inline std::string hello_with(const std::string& name, const std::string& room, const nlohmann::json& features,
                              const std::string& token = "") {
  nlohmann::json h = nlohmann::json::parse(hello(name, room));
  if (!features.is_null()) h["features"] = features;
  if (!token.empty()) h["token"] = token;
  return h.dump();
}

inline protocol::PoseFrame standing_pose(uint16_t seq) {
  protocol::PoseFrame p;
  p.flags = protocol::pose_head_valid | protocol::pose_left_valid | protocol::pose_right_valid;
  p.seq = seq;
  p.head.position = {0.0f, 1.62f, 0.0f};
  p.left.position = {-0.25f, 1.0f, -0.2f};
  p.right.position = {0.25f, 1.0f, -0.2f};
  return p;
}

}  // namespace embody::test
