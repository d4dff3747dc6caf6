// Checks the committed golden vectors (protocol/golden/vectors.json) against the C++ codec: the
// encoder must produce exactly the recorded bytes and text, the decoder exactly the recorded
// values and errors. The browser codec checks the same file (js/codec.test.mjs).
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "golden_json.hpp"
#include "golden_vectors.hpp"
#include <embody/protocol/message_json.hpp>
#include <embody/protocol/message_parse.hpp>
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/quat_pack.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include <embody/protocol/voice_frame.hpp>
#include "test_paths.hpp"

namespace embody::protocol {
namespace {

using golden::json;

using golden::vectors;

TEST(Golden, FileHasEverySection) {
  for (const char* key : {"quats", "poses", "bad_poses", "snapshots", "bad_snapshots", "voice_frames",
                          "bad_voice_frames", "voice_snapshots", "client_messages", "client_errors", "server_messages", "errors"}) {
    ASSERT_TRUE(vectors().contains(key)) << key;
    EXPECT_FALSE(vectors()[key].empty()) << key;
  }
  EXPECT_EQ(vectors()["protocol"], kProtocolVersion);
}

TEST(Golden, Quats) {
  for (const auto& v : vectors()["quats"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const uint32_t packed = pack_quat(golden::quat(v["quat"]));
    EXPECT_EQ(packed, v["packed"].get<uint32_t>());
    const uint8_t bytes[4] = {uint8_t(packed), uint8_t(packed >> 8), uint8_t(packed >> 16),
                              uint8_t(packed >> 24)};
    EXPECT_EQ(golden::to_hex(bytes), v["hex"].get<std::string>());
    EXPECT_EQ(unpack_quat(v["packed"].get<uint32_t>()), golden::quat(v["unpacked"]));
  }
}

// The frame's bytes: 128 with a hands block, 96 without.
std::string encoded_hex(const PoseFrame& p) {
  if (p.hands) return golden::to_hex(encode_pose_with_hands(p));
  return golden::to_hex(encode_pose(p));
}

TEST(Golden, Poses) {
  size_t with_hands = 0;
  for (const auto& v : vectors()["poses"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const PoseFrame in = golden::pose(v["pose"]);
    with_hands += in.hands.has_value();
    EXPECT_EQ(encoded_hex(in), v["hex"].get<std::string>());
    auto decoded = decode_pose(golden::from_hex(v["hex"]));
    ASSERT_TRUE(decoded) << decoded.error().message;
    EXPECT_EQ(*decoded, golden::pose(v["decoded"]));
  }
  EXPECT_GE(with_hands, 1u);  // the hands extension has a vector
}

// `section`'s frames are each refused by `decode` with the recorded code and message.
template <class Decode>
void expect_refusals(const char* section, Decode decode) {
  for (const auto& v : vectors()[section]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const std::vector<uint8_t> bytes = golden::from_hex(v["hex"]);
    auto r = decode(bytes);
    ASSERT_FALSE(r);
    EXPECT_EQ(wire_code(r.error().code), v["code"].get<std::string>());
    EXPECT_EQ(r.error().message, v["message"].get<std::string>());
  }
}

// The frame the writer makes of `in` (empty when it refuses).
std::vector<uint8_t> written(const Snapshot& in) {
  std::vector<uint8_t> buffer(extended_snapshot_capacity(in.entries.size()));
  SnapshotWriter w(buffer);
  if (!w.begin(in.tick, in.entries.size())) return {};
  for (const auto& e : in.entries)
    if (!w.add(e)) return {};
  auto bytes = w.finish();
  if (!bytes) return {};
  return {bytes->begin(), bytes->end()};
}

TEST(Golden, BadPoses) {
  expect_refusals("bad_poses", [](const std::vector<uint8_t>& b) { return decode_pose(b); });
}

TEST(Golden, Snapshots) {
  for (const auto& v : vectors()["snapshots"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const Snapshot in = golden::snapshot(v["snapshot"]);
    const std::vector<uint8_t> bytes = written(in);
    ASSERT_FALSE(bytes.empty());
    EXPECT_EQ(golden::to_hex(bytes), v["hex"].get<std::string>());
    auto decoded = decode_snapshot(golden::from_hex(v["hex"]));
    ASSERT_TRUE(decoded) << decoded.error().message;
    EXPECT_EQ(golden::snapshot(*decoded), v["decoded"]);
  }
}

TEST(Golden, BadSnapshots) {
  expect_refusals("bad_snapshots", [](const std::vector<uint8_t>& b) { return decode_snapshot(b); });
}

TEST(Golden, VoiceFrames) {
  for (const auto& v : vectors()["voice_frames"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const std::vector<uint8_t> data = golden::from_hex(v["data"]);
    const VoiceFrame in{0, v["seq"].get<uint16_t>(), v["capture_ms"].get<uint32_t>(), data};
    EXPECT_EQ(golden::to_hex(encode_voice(in)), v["hex"].get<std::string>());
    const std::vector<uint8_t> bytes = golden::from_hex(v["hex"]);
    auto decoded = decode_voice(bytes);
    ASSERT_TRUE(decoded) << decoded.error().message;
    EXPECT_EQ(decoded->seq, in.seq);
    EXPECT_EQ(decoded->capture_ms, in.capture_ms);
    EXPECT_EQ(golden::to_hex(decoded->payload), v["data"].get<std::string>());
  }
}

TEST(Golden, BadVoiceFrames) {
  expect_refusals("bad_voice_frames", [](const std::vector<uint8_t>& b) { return decode_voice(b); });
}

TEST(Golden, VoiceSnapshots) {
  for (const auto& v : vectors()["voice_snapshots"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const Snapshot in = golden::snapshot(v["snapshot"]);
    const std::vector<uint8_t> bytes = written(in);
    ASSERT_FALSE(bytes.empty());
    std::vector<VoiceRecord> voice;
    for (const auto& r : v["voice"])
      voice.push_back({r["speaker"].get<uint32_t>(), r["seq"].get<uint16_t>(), r["capture_ms"].get<uint32_t>(),
                       golden::from_hex(r["data"])});
    EXPECT_EQ(golden::to_hex(with_voice_records(bytes, voice)), v["hex"].get<std::string>());
    auto decoded = decode_snapshot(golden::from_hex(v["hex"]));
    ASSERT_TRUE(decoded) << decoded.error().message;
    EXPECT_EQ(decoded->voice, voice);
    EXPECT_EQ(decoded->entries.size(), in.entries.size());
  }
}

TEST(Golden, ClientMessages) {
  for (const auto& v : vectors()["client_messages"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const std::string text = v["text"];
    auto m = parse_client_message(text);
    ASSERT_TRUE(m) << m.error().message;
    EXPECT_EQ(type_name(*m), v["type"].get<std::string>());
    EXPECT_EQ(to_json(*m), text);  // the encoder reproduces the recorded text byte for byte
  }
}

TEST(Golden, ClientErrors) {
  for (const auto& v : vectors()["client_errors"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    auto r = parse_client_message(v["text"].get<std::string>());
    ASSERT_FALSE(r);
    EXPECT_EQ(wire_code(r.error().code), v["code"].get<std::string>());
    EXPECT_EQ(r.error().message, v["message"].get<std::string>());
  }
}

TEST(Golden, ServerMessages) {
  for (const auto& v : vectors()["server_messages"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const std::string text = v["text"];
    auto m = parse_server_message(text);
    ASSERT_TRUE(m) << m.error().message;
    EXPECT_EQ(type_name(*m), v["type"].get<std::string>());
    EXPECT_EQ(to_json(*m), text);
  }
}

TEST(Golden, ErrorTableMatchesTheBuild) {
  const auto& table = vectors()["errors"];
  ASSERT_EQ(table.size(), all_errors().size());
  for (size_t i = 0; i < table.size(); ++i) {
    const auto& e = all_errors()[i];
    EXPECT_EQ(table[i]["code"].get<std::string>(), e.wire);
    EXPECT_EQ(table[i]["fatal"].get<bool>(), e.fatal) << e.wire;
    EXPECT_EQ(table[i]["close_code"].get<uint16_t>(), e.close_code) << e.wire;
  }
}

std::string read_spec() {
  std::ifstream in(test::source_dir() / "protocol" / "PROTOCOL.md");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// PROTOCOL.md's error table says what the code does: every code, its fatal flag, its close code.
TEST(Spec, ErrorTableMatchesTheBuild) {
  const std::string spec = read_spec();
  ASSERT_FALSE(spec.empty());
  for (const auto& e : all_errors()) {
    const std::string row = "| `" + std::string(e.wire) + "` | " + (e.fatal ? "yes" : "no") +
                            " | " + (e.fatal ? std::to_string(e.close_code) : std::string("-")) +
                            " |";
    EXPECT_NE(spec.find(row), std::string::npos) << "PROTOCOL.md lacks the row " << row;
  }
}

// Each hex dump under a `<!-- golden: section/name -->` marker is that vector's bytes.
TEST(Spec, HexExamplesAreTheGoldenBytes) {
  const std::string spec = read_spec();
  const std::string marker = "<!-- golden: ";
  size_t checked = 0;
  for (size_t at = spec.find(marker); at != std::string::npos; at = spec.find(marker, at + 1)) {
    const size_t name_end = spec.find(" -->", at);
    const std::string ref = spec.substr(at + marker.size(), name_end - at - marker.size());
    const std::string section = ref.substr(0, ref.find('/'));
    const std::string name = ref.substr(ref.find('/') + 1);
    SCOPED_TRACE(ref);
    const json* vector = nullptr;
    for (const auto& v : vectors()[section])
      if (v["name"] == name) vector = &v;
    ASSERT_NE(vector, nullptr);
    // The block: "```" line, then lines "0000  01 07 ...", then "```".
    const size_t open = spec.find("```\n", name_end);
    const size_t close = spec.find("\n```", open + 4);
    std::istringstream lines(spec.substr(open + 4, close - open - 4));
    std::string line, hex;
    while (std::getline(lines, line)) {
      std::istringstream words(line.substr(6));  // past the offset column
      std::string byte;
      while (words >> byte) hex += byte;
    }
    EXPECT_EQ(hex, (*vector)["hex"].get<std::string>());
    ++checked;
  }
  EXPECT_GE(checked, 3u);
}

}  // namespace
}  // namespace embody::protocol
