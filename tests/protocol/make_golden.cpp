// Generates protocol/golden/vectors.json from the real C++ codec, ONCE: the file is committed and
// both the C++ test (golden_test.cpp) and the browser codec's test (js/codec.test.mjs) check it.
// Re-run only on purpose (a protocol change), and review the diff:
//   protocol_make_golden protocol/golden/vectors.json
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>

#include "golden_json.hpp"
#include <embody/protocol/message_json.hpp>
#include <embody/protocol/message_parse.hpp>
#include <embody/protocol/protocol_error.hpp>
#include <embody/protocol/quat_pack.hpp>
#include <embody/protocol/voice_frame.hpp>

using namespace embody::protocol;
using golden::json;

namespace {

Quat normalised(double x, double y, double z, double w) {
  const double n = std::sqrt(x * x + y * y + z * z + w * w);
  return {float(x / n), float(y / n), float(z / n), float(w / n)};
}

Quat axis_angle(double ax, double ay, double az, double degrees) {
  const double h = degrees * 3.14159265358979323846 / 360.0;
  const double n = std::sqrt(ax * ax + ay * ay + az * az);
  const double s = std::sin(h) / n;
  return normalised(ax * s, ay * s, az * s, std::cos(h));
}

json quat_vectors() {
  std::vector<std::pair<std::string, Quat>> cases = {
      {"identity", {0, 0, 0, 1}},
      {"negated identity", {0, 0, 0, -1}},
      {"90 about x", axis_angle(1, 0, 0, 90)},
      {"90 about y", axis_angle(0, 1, 0, 90)},
      {"-90 about z", axis_angle(0, 0, 1, -90)},
      {"180 about y", {0, 1, 0, 0}},
      {"180 about x, negative", {-1, 0, 0, 0}},
      {"all equal (tie: lowest index kept)", {0.5f, 0.5f, 0.5f, 0.5f}},
      {"x and w tie, w negative", normalised(1, 0, 0, -1)},
      {"30 about (1,2,3)", axis_angle(1, 2, 3, 30)},
      {"170 about (-1,1,0.5)", axis_angle(-1, 1, 0.5, 170)},
      {"not unit (packer normalises)", {0, 0, 2, 0}},
      {"zero (packs as identity)", {0, 0, 0, 0}},
  };
  std::mt19937 rng(20261213);
  std::normal_distribution<double> g;
  for (int i = 0; i < 8; ++i)
    cases.push_back({"random " + std::to_string(i), normalised(g(rng), g(rng), g(rng), g(rng))});
  json out = json::array();
  for (const auto& [name, q] : cases) {
    const uint32_t w = pack_quat(q);
    uint8_t bytes[4] = {uint8_t(w), uint8_t(w >> 8), uint8_t(w >> 16), uint8_t(w >> 24)};
    out.push_back(json{{"name", name},
                       {"quat", golden::quat(q)},
                       {"packed", w},
                       {"hex", golden::to_hex(bytes)},
                       {"unpacked", golden::quat(unpack_quat(w))}});
  }
  return out;
}

PoseFrame full_pose() {
  PoseFrame p;
  p.flags = pose_head_valid | pose_left_valid | pose_right_valid;
  p.seq = 513;
  p.client_time_ms = 123456789;
  p.head = {{0.125f, 1.625f, -0.25f}, axis_angle(0, 1, 0, 20)};
  p.left = {{-0.3125f, 1.0f, -0.5f}, axis_angle(1, 0, 0, -45)};
  p.right = {{0.3125f, 1.0625f, -0.4375f}, axis_angle(0.2, 1, 0.1, 60)};
  p.buttons = {0, 128, 255, 17};
  return p;
}

// A pinch of the left hand from hand tracking (thumb and index curled toward each other); the
// right hand's fingers from its controller's buttons (flag bit clear), values all the same kept
// as sent: the codec does not derive, the server does. One spread of -128 (decodes as -127).
HandsBlock pinch_hands() {
  HandsBlock h;
  h.flags = hand_left_tracked;
  h.left = {{{150, 90, 40}, {170, 120, -12}, {30, 20, 0}, {25, 15, -20}, {20, 10, -35}}};
  h.right = {{{64, 64, 0}, {255, 255, 0}, {128, 128, 0}, {128, 128, -128}, {128, 128, 127}}};
  return h;
}

json pose_vectors() {
  std::vector<std::pair<std::string, PoseFrame>> cases;
  cases.push_back({"head and both controllers", full_pose()});
  PoseFrame head_only;
  head_only.flags = pose_head_valid;
  head_only.seq = 1;
  head_only.client_time_ms = 16;
  head_only.head = {{0, 1.5f, 0}, {0, 0, 0, 1}};
  cases.push_back({"head only", head_only});
  PoseFrame wrap = full_pose();
  wrap.seq = 65535;
  wrap.client_time_ms = 4294967295u;
  wrap.buttons = {255, 255, 255, 255};
  cases.push_back({"seq and time at their maximum", wrap});
  PoseFrame loose = full_pose();
  const Quat& q = loose.head.rotation;
  loose.head.rotation = {q.x * 1.005f, q.y * 1.005f, q.z * 1.005f, q.w * 1.005f};
  cases.push_back({"head rotation 0.5% long (within tolerance, decoded normalised)", loose});
  PoseFrame ignored = full_pose();
  ignored.flags = pose_right_valid;
  ignored.head.position = {1e9f, 0, 0};  // not checked: its flag is clear
  cases.push_back({"only right valid (others ignored, decoded as identity)", ignored});
  PoseFrame pinch = full_pose();
  pinch.flags |= pose_hands;
  pinch.hands = pinch_hands();
  cases.push_back({"with hands: left pinch from hand tracking", pinch});

  json out = json::array();
  for (const auto& [name, p] : cases) {
    std::vector<uint8_t> bytes;
    if (p.hands) {
      const auto b = encode_pose_with_hands(p);
      bytes.assign(b.begin(), b.end());
    } else {
      const auto b = encode_pose(p);
      bytes.assign(b.begin(), b.end());
    }
    auto decoded = decode_pose(bytes);
    if (!decoded) throw std::runtime_error(name + ": " + decoded.error().message);
    out.push_back(json{{"name", name},
                       {"pose", golden::pose(p)},
                       {"hex", golden::to_hex(bytes)},
                       {"decoded", golden::pose(*decoded)}});
  }
  return out;
}

// The vectors of frames a decoder refuses: each case's bytes with the decoder's code and message.
// A case that decodes is a mistake in this file (thrown).
using NamedFrames = std::vector<std::pair<std::string, std::vector<uint8_t>>>;
template <class Decode>
json refusal_vectors(const NamedFrames& cases, Decode decode) {
  json out = json::array();
  for (const auto& [name, bytes] : cases) {
    auto r = decode(bytes);
    if (r) throw std::runtime_error(name + " decoded");
    out.push_back(json{{"name", name},
                       {"hex", golden::to_hex(bytes)},
                       {"code", wire_code(r.error().code)},
                       {"message", r.error().message}});
  }
  return out;
}

json bad_pose_vectors() {
  struct Case {
    std::string name;
    std::vector<uint8_t> bytes;
  };
  std::vector<Case> cases;
  auto base = encode_pose(full_pose());
  auto patched = [&](size_t offset, float v) {
    std::vector<uint8_t> b(base.begin(), base.end());
    std::memcpy(b.data() + offset, &v, 4);  // little-endian host: the generator runs on x86/arm64
    return b;
  };
  cases.push_back({"95 bytes", std::vector<uint8_t>(base.begin(), base.end() - 1)});
  {
    std::vector<uint8_t> b(base.begin(), base.end());
    b.push_back(0);
    cases.push_back({"97 bytes", b});
  }
  {
    std::vector<uint8_t> b(base.begin(), base.end());
    b[0] = 2;
    cases.push_back({"kind 2 from a client", b});
  }
  {
    // Bit 3 was reserved before the hands extension; set on a 96-byte frame it now says that a
    // hands block is missing.
    std::vector<uint8_t> b(base.begin(), base.end());
    b[1] = 0x0f;
    cases.push_back({"hands flag on a 96-byte frame", b});
  }
  cases.push_back(
      {"NaN in left position y", patched(8 + 28 + 4, std::numeric_limits<float>::quiet_NaN())});
  cases.push_back(
      {"infinity in head rotation w", patched(8 + 24, std::numeric_limits<float>::infinity())});
  cases.push_back({"right rotation 10% long", [&] {
                     auto b = std::vector<uint8_t>(base.begin(), base.end());
                     for (size_t k = 0; k < 4; ++k) {
                       float v;
                       std::memcpy(&v, b.data() + 8 + 56 + 12 + 4 * k, 4);
                       v *= 1.1f;
                       std::memcpy(b.data() + 8 + 56 + 12 + 4 * k, &v, 4);
                     }
                     return b;
                   }()});
  cases.push_back({"head 60 m from the origin", patched(8, 60.0f)});
  {
    std::vector<uint8_t> b(base.begin(), base.end());
    b[1] = 0x17;
    cases.push_back({"reserved flag bit 4", b});
  }
  PoseFrame pinch = full_pose();
  pinch.hands = pinch_hands();
  const auto with_hands = encode_pose_with_hands(pinch);
  const std::vector<uint8_t> hands_frame(with_hands.begin(), with_hands.end());
  cases.push_back({"hands flag, 127 bytes", {hands_frame.begin(), hands_frame.end() - 1}});
  {
    auto b = hands_frame;
    b.push_back(0);
    cases.push_back({"hands flag, 129 bytes", b});
  }
  {
    auto b = hands_frame;
    b[1] = 0x07;  // a hands block, but the flag clear
    cases.push_back({"128 bytes without the hands flag", b});
  }
  {
    auto b = hands_frame;
    b[kPoseFrameSize + 1] = 2;
    cases.push_back({"hands block version 2", b});
  }
  {
    auto b = hands_frame;
    b[kPoseFrameSize] = 0x05;
    cases.push_back({"hands block reserved flag bit 2", b});
  }
  NamedFrames named;
  for (const auto& c : cases) named.push_back({c.name, c.bytes});
  return refusal_vectors(named, [](const std::vector<uint8_t>& b) { return decode_pose(b); });
}

SnapshotEntry make_entry(uint32_t id, uint16_t ack, uint8_t flags, size_t bones, float seed) {
  SnapshotEntry e;
  e.id = id;
  e.ack_seq = ack;
  e.flags = flags;
  e.root_position = {seed, 0, -seed * 2};
  e.root_rotation = axis_angle(0, 1, 0, 90 * seed);
  e.scale = 1.0f + seed / 8;
  e.hips_translation = {0, 0.9375f + seed / 16, 0.03125f};
  e.bone_count = static_cast<uint8_t>(bones);
  for (size_t i = 0; i < bones; ++i) e.bones[i] = axis_angle(1, double(i) / 7, 0.5, 5.0 * i + seed);
  e.buttons = {uint8_t(10 * id), 0, 255, uint8_t(id)};
  return e;
}

// An extended entry: the arm stretch of both sides and a hands block, the left hand relayed from
// hand tracking, the right derived from the entry's buttons (as the server does).
SnapshotEntry make_extended(SnapshotEntry e, float left_stretch, float right_stretch) {
  e.flags |= entry_extended;
  e.arm_stretch = {left_stretch, right_stretch};
  HandsBlock sent = pinch_hands();
  e.hands = snapshot_hands(sent, e.buttons);
  return e;
}

std::vector<uint8_t> write_snapshot(uint32_t tick, const std::vector<SnapshotEntry>& entries) {
  std::vector<uint8_t> buffer(extended_snapshot_capacity(entries.size()));
  SnapshotWriter w(buffer);
  if (!w.begin(tick, entries.size())) throw std::runtime_error("begin");
  for (const auto& e : entries)
    if (!w.add(e)) throw std::runtime_error("add");
  auto bytes = w.finish();
  if (!bytes) throw std::runtime_error("finish");
  return {bytes->begin(), bytes->end()};
}

json snapshot_vectors() {
  std::vector<std::tuple<std::string, uint32_t, std::vector<SnapshotEntry>>> cases = {
      {"empty room", 7, {}},
      {"one avatar, 21 bones",
       72,
       {make_entry(1, 513, entry_head_tracked | entry_left_tracked | entry_right_tracked, 21, 1)}},
      {"two avatars, 21 and 15 bones",
       4294967295u,
       {make_entry(3, 65535, entry_head_tracked, 21, 2), make_entry(4000000000u, 0, 0, 15, 3)}},
      {"avatar without bones", 9, {make_entry(5, 1, 0, 0, 0.5f)}},
      {"extended: one avatar, 21 bones, hands and arm stretch",
       72,
       {make_extended(make_entry(1, 513, entry_head_tracked | entry_left_tracked | entry_right_tracked,
                                 21, 1),
                      1.0f, 1.125f)}},
      {"extended: two avatars, 21 and 15 bones",
       10,
       {make_extended(make_entry(3, 7, 7, 21, 2), 0.875f, 1.0f),
        make_extended(make_entry(4, 9, 0, 15, 3), 1.25f, 0.85f)}},
  };
  json out = json::array();
  for (const auto& [name, tick, entries] : cases) {
    const auto bytes = write_snapshot(tick, entries);
    Snapshot input{tick, entries};
    auto decoded = decode_snapshot(bytes);
    if (!decoded) throw std::runtime_error(name + ": " + decoded.error().message);
    out.push_back(json{{"name", name},
                       {"snapshot", golden::snapshot(input)},
                       {"hex", golden::to_hex(bytes)},
                       {"decoded", golden::snapshot(*decoded)}});
  }
  return out;
}

json bad_snapshot_vectors() {
  auto one = write_snapshot(72, {make_entry(1, 2, 0, 21, 1)});
  NamedFrames cases;
  cases.push_back({"7 bytes (short header)", {one.begin(), one.begin() + 7}});
  {
    auto b = one;
    b[0] = 1;
    cases.push_back({"kind 1", b});
  }
  {
    auto b = one;
    b[1] = 1;
    cases.push_back({"reserved byte set", b});
  }
  {
    auto b = one;
    b[8 + 6] = 22;
    cases.push_back({"bone_count 22", b});
  }
  cases.push_back({"last entry cut short", {one.begin(), one.end() - 1}});
  {
    auto b = one;
    b.push_back(0);
    cases.push_back({"a byte after the last entry", b});
  }
  {
    auto b = one;
    b[2] = 2;  // says two entries, holds one
    cases.push_back({"count says 2, one entry present", b});
  }
  auto ext = write_snapshot(72, {make_extended(make_entry(1, 2, 0, 21, 1), 1.0f, 1.0f)});
  cases.push_back({"extended entry cut short", {ext.begin(), ext.end() - 1}});
  {
    auto b = one;
    b[8 + 7] |= entry_extended;  // says extended, has no extension
    cases.push_back({"extension flagged on a plain entry", b});
  }
  // The voice extension (4.5): records after the entries, only with the header's voice flag.
  const std::vector<uint8_t> opus = {0x78, 0x0b, 0xe4, 0xc1};
  {
    auto b = with_voice_records(one, std::vector<VoiceRecord>{{7, 1, 1000, opus}});
    b.pop_back();
    cases.push_back({"voice record cut short", b});
  }
  {
    auto b = with_voice_records(one, std::vector<VoiceRecord>{});
    b.insert(b.end(), 11, 0);
    cases.push_back({"voice flag, 11 bytes after the entries", b});
  }
  {
    auto b = with_voice_records(one, std::vector<VoiceRecord>{{7, 1, 1000, opus}});
    b[one.size() + voice_record_offset::length] = 0;
    b[one.size() + voice_record_offset::length + 1] = 0;
    cases.push_back({"voice record of length 0", b});
  }
  {
    auto b = with_voice_records(one, std::vector<VoiceRecord>{{7, 1, 1000, std::vector<uint8_t>(505, 1)}});
    cases.push_back({"voice record of 505 bytes", b});
  }
  {
    auto b = with_voice_records(one, std::vector<VoiceRecord>{{7, 1, 1000, opus}});
    b[1] = kSnapshotVoiceFlag | 0x01;
    cases.push_back({"voice flag and a reserved bit", b});
  }
  return refusal_vectors(cases, [](const std::vector<uint8_t>& b) { return decode_snapshot(b); });
}

json voice_json(const VoiceRecord& r) {
  return json{{"speaker", r.speaker}, {"seq", r.seq}, {"capture_ms", r.capture_ms}, {"data", golden::to_hex(r.data)}};
}

// Voice frames (client to server, kind 3): an Opus-sized packet, the smallest and the largest.
json voice_frame_vectors() {
  std::vector<uint8_t> opus(60);
  for (size_t i = 0; i < opus.size(); ++i) opus[i] = uint8_t(0x78 + 37 * i);
  const std::vector<uint8_t> one_byte = {0xfc};
  const std::vector<uint8_t> largest(kMaxVoicePayload, 0xa5);
  const std::vector<std::tuple<std::string, VoiceFrame>> cases = {
      {"a 20 ms packet of 60 bytes", VoiceFrame{0, 513, 1765584123u, opus}},
      {"one byte, seq wraps", VoiceFrame{0, 65535, 0, one_byte}},
      {"the largest, 504 bytes", VoiceFrame{0, 7, 4294967295u, largest}},
  };
  json out = json::array();
  for (const auto& [name, f] : cases) {
    const auto bytes = encode_voice(f);
    auto back = decode_voice(bytes);
    if (!back) throw std::runtime_error(name + ": " + back.error().message);
    out.push_back(json{{"name", name},
                       {"seq", f.seq},
                       {"capture_ms", f.capture_ms},
                       {"data", golden::to_hex(f.payload)},
                       {"hex", golden::to_hex(bytes)}});
  }
  return out;
}

json bad_voice_frame_vectors() {
  const std::vector<uint8_t> opus = {0x78, 0x0b, 0xe4, 0xc1};
  const auto good = encode_voice(VoiceFrame{0, 1, 1000, opus});
  NamedFrames cases;
  cases.push_back({"header only (8 bytes)", {good.begin(), good.begin() + 8}});
  cases.push_back({"513 bytes", encode_voice(VoiceFrame{0, 1, 1000, std::vector<uint8_t>(505, 1)})});
  {
    auto b = good;
    b[1] = 1;
    cases.push_back({"reserved flag bit 0", b});
  }
  {
    auto b = good;
    b[0] = 1;
    cases.push_back({"kind 1", b});
  }
  return refusal_vectors(cases, [](const std::vector<uint8_t>& b) { return decode_voice(b); });
}

// Snapshots with the voice flag: the entries as in "snapshots", then the records.
json voice_snapshot_vectors() {
  const std::vector<uint8_t> opus = {0x78, 0x0b, 0xe4, 0xc1, 0x36, 0xec};
  const std::vector<uint8_t> other = {0x68, 0x81};
  const std::vector<std::tuple<std::string, uint32_t, std::vector<SnapshotEntry>, std::vector<VoiceRecord>>> cases = {
      {"one avatar and one voice record",
       72,
       {make_entry(1, 513, entry_head_tracked, 21, 1)},
       {{3, 513, 1765584123u, opus}}},
      {"two records of two speakers, no entries", 9, {}, {{3, 514, 20, opus}, {4, 0, 4294967295u, other}}},
      {"voice flag without records", 10, {make_entry(5, 1, 0, 0, 0.5f)}, {}},
  };
  json out = json::array();
  for (const auto& [name, tick, entries, voice] : cases) {
    const auto bytes = with_voice_records(write_snapshot(tick, entries), voice);
    auto decoded = decode_snapshot(bytes);
    if (!decoded) throw std::runtime_error(name + ": " + decoded.error().message);
    if (decoded->voice != voice) throw std::runtime_error(name + ": voice records do not round-trip");
    json records = json::array();
    for (const auto& r : voice) records.push_back(voice_json(r));
    out.push_back(json{{"name", name},
                       {"snapshot", golden::snapshot(Snapshot{tick, entries, {}})},
                       {"voice", records},
                       {"hex", golden::to_hex(bytes)}});
  }
  return out;
}

json client_message_vectors() {
  std::vector<std::pair<std::string, ClientMessage>> cases = {
      {"hello, required fields",
       Hello{1, "Ada", "lobby", "sample-robot", std::nullopt, std::nullopt, {}}},
      {"hello, every field",
       Hello{1, "Zoë 🎧", "room-2.b_c", "vrm/alicia", "eyJhbGciOiJIUzI1NiJ9.e30.sig", 1.82, {}}},
      {"join", Join{"studio"}},
      {"set_avatar", SetAvatar{"mannequin"}},
      {"calibrate with arm span", Calibrate{1.75, 1.7}},
      {"calibrate, height only", Calibrate{1.6, std::nullopt}},
      {"ping, fractional", Ping{12345.625}},
      {"ping, integral", Ping{1765584000000.0}},
      {"bye", Bye{}},
      {"hello with features",
       Hello{1, "Ada", "lobby", "sample-robot", std::nullopt, std::nullopt, {"hands", "future_x2"}}},
      {"hello with voice",
       Hello{1, "Ada", "lobby", "sample-robot", std::nullopt, std::nullopt, {"hands", "voice"}}},
  };
  json out = json::array();
  for (const auto& [name, m] : cases) {
    const std::string text = to_json(m);
    if (!parse_client_message(text)) throw std::runtime_error(name + " does not parse");
    out.push_back(json{{"name", name}, {"type", type_name(m)}, {"text", text}});
  }
  return out;
}

// A valid hello plus one more field (its JSON text, without braces).
std::string hello_with(const std::string& field) {
  return "{\"type\":\"hello\",\"protocol\":1,\"name\":\"n\",\"room\":\"a\",\"avatar\":\"b\"," +
         field + "}";
}

json client_error_vectors() {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"not JSON", "{\"type\":\"hello\""},
      {"not an object", "[1,2]"},
      {"too deep", "{\"type\":\"ping\",\"t\":1,\"x\":[[[[[[[[1]]]]]]]]}"},
      {"no type", "{\"room\":\"a\"}"},
      {"type not a string", "{\"type\":5}"},
      {"unknown type", "{\"type\":\"teleport\"}"},
      {"hello without name", "{\"type\":\"hello\",\"protocol\":1,\"room\":\"a\",\"avatar\":\"b\"}"},
      {"hello protocol 2",
       "{\"type\":\"hello\",\"protocol\":2,\"name\":\"n\",\"room\":\"a\",\"avatar\":\"b\"}"},
      {"hello protocol a string",
       "{\"type\":\"hello\",\"protocol\":\"1\",\"name\":\"n\",\"room\":\"a\",\"avatar\":\"b\"}"},
      {"hello name 65 bytes", "{\"type\":\"hello\",\"protocol\":1,\"name\":\"" +
                                  std::string(65, 'n') + "\",\"room\":\"a\",\"avatar\":\"b\"}"},
      {"hello room with a space",
       "{\"type\":\"hello\",\"protocol\":1,\"name\":\"n\",\"room\":\"a b\",\"avatar\":\"b\"}"},
      {"hello height 3",
       "{\"type\":\"hello\",\"protocol\":1,\"name\":\"n\",\"room\":\"a\",\"avatar\":\"b\","
       "\"height\":3}"},
      {"hello empty token",
       "{\"type\":\"hello\",\"protocol\":1,\"name\":\"n\",\"room\":\"a\",\"avatar\":\"b\","
       "\"token\":\"\"}"},
      {"join room empty", "{\"type\":\"join\",\"room\":\"\"}"},
      {"set_avatar avatar a number", "{\"type\":\"set_avatar\",\"avatar\":7}"},
      {"calibrate without height", "{\"type\":\"calibrate\"}"},
      {"calibrate arm_span 0", "{\"type\":\"calibrate\",\"height\":1.7,\"arm_span\":0}"},
      {"ping t a string", "{\"type\":\"ping\",\"t\":\"now\"}"},
      {"hello features not an array", hello_with("\"features\":\"hands\"")},
      {"hello features with 9 entries",
       hello_with("\"features\":[\"a\",\"b\",\"c\",\"d\",\"e\",\"f\",\"g\",\"h\",\"i\"]")},
      {"hello feature with an upper-case letter", hello_with("\"features\":[\"hands\",\"x\",\"Hands\"]")},
      {"hello feature empty", hello_with("\"features\":[\"\"]")},
      {"hello feature 33 bytes", hello_with("\"features\":[\"" + std::string(33, 'f') + "\"]")},
      {"hello feature a number", hello_with("\"features\":[\"hands\",7]")},
  };
  json out = json::array();
  for (const auto& [name, text] : cases) {
    auto r = parse_client_message(text);
    if (r) throw std::runtime_error(name + " parsed");
    out.push_back(json{{"name", name},
                       {"text", text},
                       {"code", wire_code(r.error().code)},
                       {"message", r.error().message}});
  }
  return out;
}

json server_message_vectors() {
  std::vector<std::pair<std::string, ServerMessage>> cases = {
      {"welcome, alone", Welcome{1, 7, "lobby", 72, {}, {}}},
      {"welcome, two peers",
       Welcome{1, 9, "studio", 90, {{3, "Ada", "sample-robot"}, {4, "Bo \"B\"", "mannequin"}}, {}}},
      {"peer_joined", PeerJoined{{12, "Cy", "vrm/alicia"}}},
      {"peer_left", PeerLeft{12}},
      {"peer_avatar", PeerAvatar{12, "mannequin"}},
      {"error, not fatal",
       to_message(Error{protocol_error::name_too_long, "hello.name: longer than 64 bytes"})},
      {"error, fatal", to_message(Error{protocol_error::stalled, "no write completed for 5 s"})},
      {"pong", Pong{12345.625, 1765584000123.5}},
      {"redirect", Redirect{"wss://node-b.example:8443/ws"}},
      {"welcome with features", Welcome{1, 7, "lobby", 72, {{3, "Ada", "sample-robot"}}, {"hands"}}},
      {"welcome with voice", Welcome{1, 7, "lobby", 72, {{3, "Ada", "sample-robot"}}, {"hands", "voice"}}},
  };
  json out = json::array();
  for (const auto& [name, m] : cases) {
    const std::string text = to_json(m);
    auto back = parse_server_message(text);
    if (!back || !(*back == m)) throw std::runtime_error(name + " does not round-trip");
    out.push_back(json{{"name", name}, {"type", type_name(m)}, {"text", text}});
  }
  return out;
}

json error_table() {
  json out = json::array();
  for (const auto& e : all_errors())
    out.push_back(json{{"code", e.wire}, {"fatal", e.fatal}, {"close_code", e.close_code}});
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: protocol_make_golden OUT.json\n";
    return 2;
  }
  json doc;
  doc["about"] =
      "Golden vectors of Embody wire protocol v1, generated once by "
      "tests/protocol/make_golden.cpp from the C++ codec; checked by "
      "tests/protocol/golden_test.cpp and tests/protocol/js/codec.test.mjs. Floats are "
      "float32 values written as exact decimals; hex is the frame's bytes in order.";
  doc["protocol"] = kProtocolVersion;
  doc["quats"] = quat_vectors();
  doc["poses"] = pose_vectors();
  doc["bad_poses"] = bad_pose_vectors();
  doc["snapshots"] = snapshot_vectors();
  doc["bad_snapshots"] = bad_snapshot_vectors();
  doc["voice_frames"] = voice_frame_vectors();
  doc["bad_voice_frames"] = bad_voice_frame_vectors();
  doc["voice_snapshots"] = voice_snapshot_vectors();
  doc["client_messages"] = client_message_vectors();
  doc["client_errors"] = client_error_vectors();
  doc["server_messages"] = server_message_vectors();
  doc["errors"] = error_table();
  std::ofstream out(argv[1]);
  out << doc.dump(1) << "\n";
  if (!out) {
    std::cerr << "cannot write " << argv[1] << "\n";
    return 1;
  }
  return 0;
}
