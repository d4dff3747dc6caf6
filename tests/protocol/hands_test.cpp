// The "hands" extension's codec (PROTOCOL.md 4.4): the hands block, 128-byte pose frames,
// extended snapshot entries, the button-derived curls, and hello/welcome features.
#include <embody/protocol/hands_block.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "alloc_counter.hpp"
#include <embody/protocol/byte_io.hpp>
#include <embody/protocol/message_json.hpp>
#include <embody/protocol/message_parse.hpp>
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include <embody/protocol/snapshot_scan.hpp>

namespace embody::protocol {
namespace {

HandsBlock pinch() {
  HandsBlock h;
  h.flags = hand_left_tracked | hand_right_tracked;
  h.left = {{{150, 90, 40}, {170, 120, -12}, {30, 20, 0}, {25, 15, -20}, {20, 10, -127}}};
  h.right = {{{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {10, 11, 12}, {255, 254, 127}}};
  return h;
}

PoseFrame pose_with_hands() {
  PoseFrame p;
  p.flags = pose_head_valid | pose_hands;
  p.seq = 77;
  p.head = {{0, 1.6f, 0}, {0, 0, 0, 1}};
  p.buttons = {10, 20, 30, 40};
  p.hands = pinch();
  return p;
}

Error pose_error(std::span<const uint8_t> bytes) {
  auto r = decode_pose(bytes);
  EXPECT_FALSE(r);
  return r ? Error{} : r.error();
}

TEST(HandsBlock, LayoutIsThePrototcolTable) {
  uint8_t b[kHandsBlockSize] = {};
  put_hands(b, pinch());
  EXPECT_EQ(b[0], 3);  // hand_flags
  EXPECT_EQ(b[1], 1);  // version
  EXPECT_EQ(b[2], 150);  // left thumb curl_base
  EXPECT_EQ(b[3], 90);   // left thumb curl_tip
  EXPECT_EQ(b[4], 40);   // left thumb spread
  EXPECT_EQ(b[5 + 2], uint8_t(-12));  // left index spread, two's complement
  EXPECT_EQ(b[2 + 12 + 2], uint8_t(-127));  // left little spread
  EXPECT_EQ(b[17], 1);   // right thumb curl_base at offset 17
  EXPECT_EQ(b[31], 127);  // right little spread: the block's last byte
  EXPECT_EQ(get_hands(b), pinch());
}

TEST(HandsBlock, SpreadOfMinus128ReadsAsMinus127) {
  uint8_t b[kHandsBlockSize] = {};
  put_hands(b, HandsBlock{});
  b[hands_offset::right + 3 * 2 + 2] = 0x80;  // right middle spread
  EXPECT_EQ(get_hands(b).right[size_t(Finger::middle)].spread, -127);
}

TEST(HandsBlock, ChecksVersionThenReservedFlags) {
  HandsBlock h = pinch();
  EXPECT_FALSE(check_hands(h));
  h.version = 2;
  h.flags = 0xff;
  ASSERT_TRUE(check_hands(h));
  EXPECT_EQ(check_hands(h)->message, "pose.hands.version: 2, expected 1");
  h.version = 1;
  EXPECT_EQ(check_hands(h)->message, "pose.hands.flags: reserved bits set");
  EXPECT_EQ(check_hands(h)->code, protocol_error::pose_invalid);
}

TEST(HandsBlock, CurlsFromButtonsFollowTheRule) {
  const HandCurls c = curls_from_buttons(/*grip*/ 201, /*trigger*/ 31);
  EXPECT_EQ(c[size_t(Finger::thumb)], (FingerCurl{100, 100, 0}));  // max(201, 31) / 2, rounded down
  EXPECT_EQ(c[size_t(Finger::index)], (FingerCurl{31, 31, 0}));
  for (Finger f : {Finger::middle, Finger::ring, Finger::little})
    EXPECT_EQ(c[size_t(f)], (FingerCurl{201, 201, 0}));
  EXPECT_EQ(curls_from_buttons(0, 255)[0], (FingerCurl{127, 127, 0}));
}

TEST(HandsBlock, SnapshotHandsRelayTrackedHandsAndDeriveTheOthers) {
  const Buttons buttons{200, 60, 0, 255};
  HandsBlock sent = pinch();
  sent.flags = hand_right_tracked;
  const HandsBlock out = snapshot_hands(sent, buttons);
  EXPECT_EQ(out.flags, hand_right_tracked);
  EXPECT_EQ(out.version, 1);
  EXPECT_EQ(out.right, sent.right);                     // relayed as sent
  EXPECT_EQ(out.left, curls_from_buttons(200, 60));     // derived from the left buttons
  const HandsBlock none = snapshot_hands(HandsBlock{}, buttons);  // no block: both derived
  EXPECT_EQ(none.flags, 0);
  EXPECT_EQ(none.right, curls_from_buttons(0, 255));
}

TEST(PoseFrameHands, RoundTripsIn128Bytes) {
  const PoseFrame p = pose_with_hands();
  const auto bytes = encode_pose_with_hands(p);
  static_assert(std::tuple_size_v<decltype(bytes)> == 128);
  EXPECT_EQ(bytes[1], pose_head_valid | pose_hands);
  auto back = decode_pose(bytes);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, p);
  ASSERT_TRUE(back->hands);
  EXPECT_EQ(*back->hands, pinch());
}

TEST(PoseFrameHands, EncoderSetsBit3AndTheOldEncoderStays96) {
  PoseFrame p = pose_with_hands();
  p.flags = pose_head_valid;  // bit 3 not set by the caller
  const auto with = encode_pose_with_hands(p);
  EXPECT_EQ(with[1], pose_head_valid | pose_hands);
  const auto plain = encode_pose(p);  // 96 bytes: the hands are not written
  EXPECT_EQ(plain.size(), 96u);
  auto back = decode_pose(plain);
  ASSERT_TRUE(back);
  EXPECT_FALSE(back->hands);
}

TEST(PoseFrameHands, SizeErrorsFollowFlagBit3) {
  const auto b = encode_pose_with_hands(pose_with_hands());
  const std::vector<uint8_t> full(b.begin(), b.end());
  Error e = pose_error(std::span(full).first(127));
  EXPECT_EQ(e.code, protocol_error::bad_frame_size);
  EXPECT_EQ(e.message, "pose: 127 bytes, expected 128 (hands block flagged)");
  EXPECT_TRUE(e.fatal());
  auto longer = full;
  longer.push_back(0);
  EXPECT_EQ(pose_error(longer).message, "pose: 129 bytes, expected 128 (hands block flagged)");
  EXPECT_EQ(pose_error(std::span(full).first(96)).message,
            "pose: 96 bytes, expected 128 (hands block flagged)");
  auto unflagged = full;
  unflagged[1] &= ~pose_hands;
  EXPECT_EQ(pose_error(unflagged).message, "pose: 128 bytes, expected 96");
  const uint8_t one[1] = {1};
  EXPECT_EQ(pose_error(one).message, "pose: 1 bytes, expected 96");
}

TEST(PoseFrameHands, BadBlocksArePoseInvalidNotFatal) {
  auto b = encode_pose_with_hands(pose_with_hands());
  b[kPoseFrameSize + hands_offset::version] = 2;
  Error e = pose_error(b);
  EXPECT_EQ(e.code, protocol_error::pose_invalid);
  EXPECT_FALSE(e.fatal());
  EXPECT_EQ(e.message, "pose.hands.version: 2, expected 1");
  b[kPoseFrameSize + hands_offset::version] = 1;
  b[kPoseFrameSize + hands_offset::flags] = 0x04;
  EXPECT_EQ(pose_error(b).message, "pose.hands.flags: reserved bits set");
  // Bit 4 of the frame's own flags is still reserved.
  auto r = encode_pose_with_hands(pose_with_hands());
  r[1] |= 0x10;
  EXPECT_EQ(pose_error(r).message, "pose.flags: reserved bits set");
}

TEST(PoseFrameHands, DecodeAllocatesNothing) {
  const auto b = encode_pose_with_hands(pose_with_hands());
  test::AllocationScope scope;
  EXPECT_TRUE(decode_pose(b));
  EXPECT_EQ(scope.count(), 0u);
}

SnapshotEntry entry(uint32_t id, uint8_t bones, bool extended) {
  SnapshotEntry e;
  e.id = id;
  e.ack_seq = 9;
  e.flags = entry_head_tracked | (extended ? entry_extended : 0);
  e.bone_count = bones;
  e.buttons = {1, 2, 3, 4};
  e.arm_stretch = {1.0f, 1.125f};
  e.hands = pinch();
  return e;
}

std::vector<uint8_t> encode(const std::vector<SnapshotEntry>& entries) {
  std::vector<uint8_t> buffer(extended_snapshot_capacity(entries.size()));
  SnapshotWriter w(buffer);
  EXPECT_TRUE(w.begin(1, entries.size()));
  for (const auto& e : entries) EXPECT_TRUE(w.add(e));
  auto bytes = w.finish();
  EXPECT_TRUE(bytes);
  return bytes ? std::vector<uint8_t>(bytes->begin(), bytes->end()) : std::vector<uint8_t>{};
}

TEST(SnapshotExtension, SizesAndLayout) {
  EXPECT_EQ(snapshot_entry_size(21), 128u);
  EXPECT_EQ(snapshot_entry_size(21, true), 164u);
  EXPECT_EQ(snapshot_entry_size(0, true), 80u);
  EXPECT_EQ(extended_snapshot_capacity(25), 8u + 25 * 164);
  const auto b = encode({entry(5, 2, true)});
  ASSERT_EQ(b.size(), 8u + 44 + 8 + 36);
  const uint8_t* ext = b.data() + 8 + 52;  // after the buttons
  EXPECT_EQ(ext[-1], 4);  // right_trigger, the last button byte
  EXPECT_EQ(le::get_u16(ext + 0), 32768);  // 1.0
  EXPECT_EQ(le::get_u16(ext + 2), 36864);  // 1.125
  EXPECT_EQ(get_hands(ext + 4), pinch());
}

TEST(SnapshotExtension, RoundTripsAndPlainEntriesReadAsDefaults) {
  const auto b = encode({entry(1, 21, true), entry(2, 15, false)});
  auto s = decode_snapshot(b);
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_EQ(s->entries.size(), 2u);
  EXPECT_TRUE(s->entries[0].extended());
  EXPECT_EQ(s->entries[0].arm_stretch, (std::array<float, 2>{1.0f, 1.125f}));
  EXPECT_EQ(s->entries[0].hands, pinch());
  EXPECT_EQ(s->entries[1].buttons, (Buttons{1, 2, 3, 4}));
  EXPECT_FALSE(s->entries[1].extended());
  EXPECT_EQ(s->entries[1].arm_stretch, (std::array<float, 2>{1.0f, 1.0f}));
  EXPECT_EQ(s->entries[1].hands, HandsBlock{});
  SnapshotHeader header;
  std::vector<size_t> sizes;
  EXPECT_FALSE(walk_snapshot(b, header, [&](const SnapshotEntryView& v) { sizes.push_back(v.size()); }));
  EXPECT_EQ(sizes, (std::vector<size_t>{164, 104}));
  EXPECT_EQ(scan_snapshot(b, 2).self_ack, 9);
}

TEST(SnapshotExtension, ArmStretchRoundsAndClamps) {
  EXPECT_EQ(encode_arm_stretch(1.0f), 32768);
  EXPECT_EQ(encode_arm_stretch(0.85f), 27853);  // 27852.8
  EXPECT_EQ(encode_arm_stretch(1.25f), 40960);
  EXPECT_EQ(encode_arm_stretch(3.0f), 65535);
  EXPECT_EQ(encode_arm_stretch(-0.5f), 0);
  EXPECT_EQ(encode_arm_stretch(std::nanf("")), 32768);
  EXPECT_EQ(encode_arm_stretch(INFINITY), 32768);
  EXPECT_FLOAT_EQ(decode_arm_stretch(27853), 27853.0f / 32768.0f);
}

TEST(SnapshotExtension, ExtendedEntryCutShortIsBadFrameSize) {
  const auto b = encode({entry(1, 21, true)});
  for (size_t cut : {1u, 20u, 35u, 36u}) {
    auto r = decode_snapshot(std::span(b).first(b.size() - cut));
    ASSERT_FALSE(r) << cut;
    EXPECT_EQ(r.error().code, protocol_error::bad_frame_size);
    EXPECT_EQ(r.error().message, "snapshot.entries[0]: truncated");
  }
}

TEST(SnapshotExtension, WriterNeedsRoomForTheExtension) {
  std::vector<uint8_t> buffer(snapshot_capacity(1));  // fits a plain entry only
  SnapshotWriter w(buffer);
  ASSERT_TRUE(w.begin(1, 1));
  auto r = w.add(entry(1, 21, true));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "snapshot writer: buffer full");
}

TEST(HelloFeatures, ParsedAndWrittenOnlyWhenPresent) {
  const std::string text =
      R"({"type":"hello","protocol":1,"name":"n","room":"a","avatar":"b","features":["hands","x_2"]})";
  auto m = parse_client_message(text);
  ASSERT_TRUE(m) << m.error().message;
  const auto& h = std::get<Hello>(*m);
  EXPECT_EQ(h.features, (std::vector<std::string>{"hands", "x_2"}));
  EXPECT_EQ(to_json(h), text);
  Hello none = h;
  none.features.clear();
  EXPECT_EQ(to_json(none).find("features"), std::string::npos);
  // Exactly 8 entries of 32 bytes pass.
  std::string eight = R"({"type":"hello","protocol":1,"name":"n","room":"a","avatar":"b","features":[)";
  for (int i = 0; i < 8; ++i) eight += (i ? ",\"" : "\"") + std::string(32, char('a' + i)) + "\"";
  EXPECT_TRUE(parse_client_message(eight + "]}"));
}

TEST(HelloFeatures, BadFeaturesNameTheEntry) {
  const std::string head = R"({"type":"hello","protocol":1,"name":"n","room":"a","avatar":"b","features":)";
  const std::pair<std::string, std::string> cases[] = {
      {"{}", "hello.features: expected an array"},
      {R"(["a","b","c","d","e","f","g","h","i"])", "hello.features: more than 8 entries"},
      {R"(["hands","ok","a-b"])", "hello.features[2]: characters outside [a-z0-9_]"},
      {R"(["hands",""])", "hello.features[1]: empty"},
      {R"([null])", "hello.features[0]: expected a string"},
      {"[\"" + std::string(33, 'a') + "\"]", "hello.features[0]: longer than 32 bytes"},
  };
  for (const auto& [features, message] : cases) {
    auto r = parse_client_message(head + features + "}");
    ASSERT_FALSE(r) << features;
    EXPECT_EQ(r.error().code, protocol_error::bad_field);
    EXPECT_EQ(r.error().message, message);
  }
}

TEST(WelcomeFeatures, WrittenOnlyWhenNonEmptyAndParsedBack) {
  Welcome w{1, 7, "lobby", 72, {}, {}};
  EXPECT_EQ(to_json(w), R"({"type":"welcome","protocol":1,"id":7,"room":"lobby","tick_rate":72,"peers":[]})");
  w.features = {std::string(kFeatureHands)};
  const std::string text = to_json(w);
  EXPECT_EQ(text, R"({"type":"welcome","protocol":1,"id":7,"room":"lobby","tick_rate":72,"peers":[],"features":["hands"]})");
  auto back = parse_server_message(text);
  ASSERT_TRUE(back);
  EXPECT_EQ(std::get<Welcome>(*back), w);
  auto bad = parse_server_message(R"({"type":"welcome","protocol":1,"id":7,"room":"l","tick_rate":72,"peers":[],"features":[3]})");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "welcome.features[0]: expected a string");
}

}  // namespace
}  // namespace embody::protocol
