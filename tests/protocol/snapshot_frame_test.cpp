#include <embody/protocol/snapshot_frame.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "alloc_counter.hpp"
#include <embody/protocol/byte_io.hpp>
#include <embody/protocol/quat_pack.hpp>

namespace embody::protocol {
namespace {

Quat axis_angle(double ax, double ay, double az, double rad) {
  const double n = std::sqrt(ax * ax + ay * ay + az * az);
  const double s = std::sin(rad / 2) / n;
  return {float(ax * s), float(ay * s), float(az * s), float(std::cos(rad / 2))};
}

SnapshotEntry entry(uint32_t id, size_t bones) {
  SnapshotEntry e;
  e.id = id;
  e.ack_seq = static_cast<uint16_t>(1000 + id);
  e.flags = entry_head_tracked | entry_right_tracked;
  e.root_position = {float(id), 0.0f, -1.5f};
  e.root_rotation = axis_angle(0, 1, 0, 0.3 * id);
  e.scale = 1.125f;
  e.hips_translation = {0.01f, 0.95f, -0.02f};
  e.bone_count = static_cast<uint8_t>(bones);
  for (size_t i = 0; i < bones; ++i)
    e.bones[i] = axis_angle(1, 0.5, double(i), 0.05 * i + 0.01 * id);
  e.buttons = {uint8_t(id), 10, 20, 30};
  return e;
}

void expect_entry_near(const SnapshotEntry& got, const SnapshotEntry& want) {
  EXPECT_EQ(got.id, want.id);
  EXPECT_EQ(got.ack_seq, want.ack_seq);
  EXPECT_EQ(got.flags, want.flags);
  EXPECT_EQ(got.root_position, want.root_position);  // f32 on the wire: exact
  EXPECT_EQ(got.scale, want.scale);
  EXPECT_EQ(got.hips_translation, want.hips_translation);
  EXPECT_EQ(got.buttons, want.buttons);
  EXPECT_LT(quat_angle(got.root_rotation, want.root_rotation), 0.005);
  ASSERT_EQ(got.bone_count, want.bone_count);
  for (size_t i = 0; i < got.bone_count; ++i)
    EXPECT_LT(quat_angle(got.bones[i], want.bones[i]), 0.005) << "bone " << i;
}

std::vector<uint8_t> encode(uint32_t tick, const std::vector<SnapshotEntry>& entries) {
  std::vector<uint8_t> buffer(snapshot_capacity(entries.size()));
  SnapshotWriter w(buffer);
  EXPECT_TRUE(w.begin(tick, entries.size()));
  for (const auto& e : entries) EXPECT_TRUE(w.add(e));
  auto bytes = w.finish();
  EXPECT_TRUE(bytes);
  return {bytes->begin(), bytes->end()};
}

void expect_error(std::span<const uint8_t> bytes, protocol_error code, const std::string& message) {
  auto r = decode_snapshot(bytes);
  ASSERT_FALSE(r) << message;
  EXPECT_EQ(r.error().code, code) << r.error().message;
  EXPECT_EQ(r.error().message, message);
}

TEST(SnapshotFrame, Sizes) {
  EXPECT_EQ(snapshot_entry_size(21), 128u);  // 44 + 4 * 21
  EXPECT_EQ(snapshot_entry_size(0), 44u);
  EXPECT_EQ(snapshot_capacity(25), 8u + 25 * 128);
  const auto bytes = encode(1, {entry(1, 21), entry(2, 15)});
  EXPECT_EQ(bytes.size(), 8u + 128 + 104);
}

TEST(SnapshotFrame, RoundTrip) {
  const std::vector<SnapshotEntry> in = {entry(1, 21), entry(2, 15), entry(3, 0), entry(70000, 21)};
  const auto bytes = encode(123456, in);
  auto out = decode_snapshot(bytes);
  ASSERT_TRUE(out) << out.error().message;
  EXPECT_EQ(out->tick, 123456u);
  ASSERT_EQ(out->entries.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) expect_entry_near(out->entries[i], in[i]);
}

TEST(SnapshotFrame, ByteLayout) {
  const SnapshotEntry e = entry(0x01020304, 2);
  const auto b = encode(0xaabbccdd, {e});
  ASSERT_EQ(b.size(), 8u + 44 + 8);
  EXPECT_EQ(b[0], 2);  // kind
  EXPECT_EQ(b[1], 0);  // reserved
  EXPECT_EQ(le::get_u16(&b[2]), 1);
  EXPECT_EQ(le::get_u32(&b[4]), 0xaabbccddu);
  EXPECT_EQ(b[4], 0xdd);  // little-endian
  const uint8_t* p = &b[8];
  EXPECT_EQ(p[0], 0x04);
  EXPECT_EQ(le::get_u32(p + 0), 0x01020304u);
  EXPECT_EQ(le::get_u16(p + 4), e.ack_seq);
  EXPECT_EQ(p[6], 2);  // bone_count
  EXPECT_EQ(p[7], e.flags);
  EXPECT_EQ(le::get_f32(p + 8), e.root_position.x);
  EXPECT_EQ(le::get_f32(p + 16), e.root_position.z);
  EXPECT_EQ(le::get_u32(p + 20), pack_quat(e.root_rotation));
  EXPECT_EQ(le::get_f32(p + 24), e.scale);
  EXPECT_EQ(le::get_f32(p + 28), e.hips_translation.x);
  EXPECT_EQ(le::get_f32(p + 36), e.hips_translation.z);
  EXPECT_EQ(le::get_u32(p + 40), pack_quat(e.bones[0]));
  EXPECT_EQ(le::get_u32(p + 44), pack_quat(e.bones[1]));
  EXPECT_EQ(p[48], e.buttons.left_grip);
  EXPECT_EQ(p[51], e.buttons.right_trigger);
}

TEST(SnapshotFrame, WriterIsReusableAndAllocatesNothing) {
  std::vector<SnapshotEntry> entries;
  for (uint32_t i = 0; i < 25; ++i) entries.push_back(entry(i + 1, 21));
  std::vector<uint8_t> buffer(snapshot_capacity(25));
  SnapshotWriter w(buffer);
  size_t size = 0;
  {
    test::AllocationScope scope;
    for (uint32_t tick = 0; tick < 10; ++tick) {
      ASSERT_TRUE(w.begin(tick, entries.size()));
      for (const auto& e : entries) ASSERT_TRUE(w.add(e));
      auto bytes = w.finish();
      ASSERT_TRUE(bytes);
      size = bytes->size();
    }
    EXPECT_EQ(scope.count(), 0u);
  }
  EXPECT_EQ(size, snapshot_capacity(25));
  auto out = decode_snapshot(std::span(buffer).first(size));
  ASSERT_TRUE(out);
  EXPECT_EQ(out->tick, 9u);
}

TEST(SnapshotFrame, DecodeIntoReusesStorage) {
  const auto bytes = encode(5, {entry(1, 21), entry(2, 21)});
  Snapshot s;
  ASSERT_TRUE(decode_snapshot(bytes, s));
  test::AllocationScope scope;
  ASSERT_TRUE(decode_snapshot(bytes, s));
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(s.entries.size(), 2u);
}

TEST(SnapshotFrame, WriterMisuse) {
  std::vector<uint8_t> buffer(snapshot_capacity(2));
  SnapshotWriter w(buffer);
  auto r = w.add(entry(1, 21));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, protocol_error::internal);
  EXPECT_EQ(r.error().message, "snapshot writer: add before begin");
  EXPECT_EQ(w.finish().error().message, "snapshot writer: finish before begin");

  ASSERT_TRUE(w.begin(1, 2));
  ASSERT_TRUE(w.add(entry(1, 21)));
  EXPECT_EQ(w.finish().error().message, "snapshot writer: 1 entries added, begin said 2");
  ASSERT_TRUE(w.add(entry(2, 21)));
  EXPECT_EQ(w.add(entry(3, 21)).error().message,
            "snapshot writer: more entries than begin's count");
  EXPECT_TRUE(w.finish());

  ASSERT_TRUE(w.begin(2, 1));
  SnapshotEntry too_many = entry(1, 21);
  too_many.bone_count = 22;
  EXPECT_EQ(w.add(too_many).error().message, "snapshot writer: bone_count over 21");

  EXPECT_EQ(w.begin(3, 70000).error().message, "snapshot writer: more than 65535 avatars");
}

TEST(SnapshotFrame, WriterRefusesToOverrunItsBuffer) {
  std::vector<uint8_t> buffer(snapshot_capacity(2) - 1);
  SnapshotWriter w(buffer);
  ASSERT_TRUE(w.begin(1, 2));
  ASSERT_TRUE(w.add(entry(1, 21)));
  auto r = w.add(entry(2, 21));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "snapshot writer: buffer full");
  std::vector<uint8_t> tiny(7);
  w.reset(tiny);
  EXPECT_EQ(w.begin(1, 0).error().message, "snapshot writer: buffer smaller than the header");
}

TEST(SnapshotFrame, EmptyRoom) {
  const auto bytes = encode(99, {});
  ASSERT_EQ(bytes.size(), 8u);
  auto out = decode_snapshot(bytes);
  ASSERT_TRUE(out);
  EXPECT_EQ(out->tick, 99u);
  EXPECT_TRUE(out->entries.empty());
}

TEST(SnapshotFrame, DecodeErrorsNameThePlace) {
  const auto good = encode(1, {entry(1, 21), entry(2, 21)});
  expect_error(std::span(good).first(7), protocol_error::bad_frame_size,
               "snapshot: 7 bytes, shorter than the header");
  auto b = good;
  b[0] = 1;
  expect_error(b, protocol_error::bad_frame_kind, "snapshot.kind: 1, expected 2");
  const auto pose_like = std::vector<uint8_t>{1, 7, 0};
  expect_error(pose_like, protocol_error::bad_frame_kind, "snapshot.kind: 1, expected 2");
  b = good;
  b[1] = 9;
  expect_error(b, protocol_error::bad_field, "snapshot.reserved: not zero");
  b = good;
  b[8 + 128 + 6] = 30;
  expect_error(b, protocol_error::bad_field, "snapshot.entries[1].bone_count: 30, at most 21");
  expect_error(std::span(good).first(good.size() - 1), protocol_error::bad_frame_size,
               "snapshot.entries[1]: truncated");
  expect_error(std::span(good).first(8 + 128 + 20), protocol_error::bad_frame_size,
               "snapshot.entries[1]: truncated");
  b = good;
  b.push_back(0);
  b.push_back(0);
  expect_error(b, protocol_error::bad_frame_size, "snapshot: 2 bytes after the last entry");
  b = good;
  b[2] = 3;
  expect_error(b, protocol_error::bad_frame_size, "snapshot.entries[2]: truncated");
}

}  // namespace
}  // namespace embody::protocol
