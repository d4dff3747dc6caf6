// Helpers the upload tests share (upload_test.cpp, cluster_upload_test.cpp): reading corpus
// files, embedding a .gltf's buffers, POST /api/avatars, an error's code, a hello wearing an
// avatar, and whether a viewer sees a wearer's body.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include <embody/protocol/snapshot_frame.hpp>
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {

inline std::string read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline std::string base64(const std::string& in) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out += kAlphabet[(v >> (6 * k)) & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint8_t(in[i]) << 16;
    out += kAlphabet[(v >> 18) & 63], out += kAlphabet[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += kAlphabet[(v >> 18) & 63], out += kAlphabet[(v >> 12) & 63], out += kAlphabet[(v >> 6) & 63], out += "=";
  }
  return out;
}

// A .gltf with its one external buffer embedded as a data: URI (what an upload must be).
inline std::string embedded_gltf(const std::filesystem::path& gltf) {
  nlohmann::json doc = nlohmann::json::parse(read_bytes(gltf));
  for (auto& b : doc["buffers"]) {
    const std::string uri = b["uri"];
    b["uri"] = "data:application/octet-stream;base64," + base64(read_bytes(gltf.parent_path() / uri));
  }
  return doc.dump();
}

inline HttpResult upload(uint16_t port, const std::string& body, const std::string& type = "model/gltf-binary",
                         const std::string& query = "") {
  return http_post(port, {"/api/avatars" + query, type, body, {}});
}

inline std::string code_of(const HttpResult& r) {
  auto j = nlohmann::json::parse(r.body, nullptr, false);
  return j.is_object() && j.contains("code") ? j["code"].get<std::string>() : "(no code: " + r.body + ")";
}

inline std::string hello_wearing(const std::string& name, const std::string& room, const std::string& avatar) {
  nlohmann::json h = nlohmann::json::parse(hello(name, room));
  h["avatar"] = avatar;
  return h.dump();
}

// Whether `viewer` gets a snapshot with `wearer`'s entry carrying bones (the avatar was found
// and posed) within `within`.
inline bool sees_with_bones(WsClient& viewer, uint32_t wearer, std::chrono::milliseconds within) {
  return viewer
      .read_until(
          [&](const WsMessage& m) {
            if (!m.binary) return false;
            auto s = protocol::decode_snapshot(m.bytes());
            if (!s) return false;
            for (const auto& e : s->entries)
              if (e.id == wearer && e.bone_count > 0) return true;
            return false;
          },
          within)
      .has_value();
}

}  // namespace embody::test
