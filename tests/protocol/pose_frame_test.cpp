#include <embody/protocol/pose_frame.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "alloc_counter.hpp"
#include <embody/protocol/byte_io.hpp>

namespace embody::protocol {
namespace {

PoseFrame sample() {
  PoseFrame p;
  p.flags = pose_head_valid | pose_left_valid | pose_right_valid;
  p.seq = 0x1234;
  p.client_time_ms = 0xa1b2c3d4;
  p.head = {{0.5f, 1.5f, -0.25f}, {0, 0.6f, 0, 0.8f}};
  p.left = {{-0.25f, 1.0f, -0.5f}, {0.6f, 0, 0, 0.8f}};
  p.right = {{0.25f, 1.0f, -0.5f}, {0, 0, 0.6f, 0.8f}};
  p.buttons = {1, 2, 254, 255};
  return p;
}

// Offsets of PROTOCOL.md's pose layout table.
constexpr size_t kHead = 8, kLeft = 36, kRight = 64;

std::vector<uint8_t> with_float(std::array<uint8_t, kPoseFrameSize> bytes, size_t offset, float v) {
  le::put_f32(bytes.data() + offset, v);
  return {bytes.begin(), bytes.end()};
}

void expect_error(std::span<const uint8_t> bytes, protocol_error code, const std::string& message,
                  const PoseLimits& limits = {}) {
  auto r = decode_pose(bytes, limits);
  ASSERT_FALSE(r) << message;
  EXPECT_EQ(r.error().code, code) << r.error().message;
  EXPECT_EQ(r.error().message, message);
}

TEST(PoseFrame, RoundTripIsExact) {
  const PoseFrame p = sample();
  const auto bytes = encode_pose(p);
  auto back = decode_pose(bytes);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, p);  // 0.6/0.8 quaternions are unit in float: normalising keeps them
}

TEST(PoseFrame, HeaderBytesAreLittleEndian) {
  const auto b = encode_pose(sample());
  EXPECT_EQ(b[0], 1);
  EXPECT_EQ(b[1], 0x07);
  EXPECT_EQ(b[2], 0x34);
  EXPECT_EQ(b[3], 0x12);
  EXPECT_EQ(b[4], 0xd4);
  EXPECT_EQ(b[5], 0xc3);
  EXPECT_EQ(b[6], 0xb2);
  EXPECT_EQ(b[7], 0xa1);
  // head.px = 0.5f = 0x3f000000, stored low byte first.
  EXPECT_EQ(b[kHead + 0], 0x00);
  EXPECT_EQ(b[kHead + 3], 0x3f);
  // right.qw = 0.8f at the last float of the right pose.
  float qw;
  std::memcpy(&qw, b.data() + kRight + 24, 4);
  EXPECT_EQ(qw, 0.8f);
  EXPECT_EQ(b[92], 1);
  EXPECT_EQ(b[93], 2);
  EXPECT_EQ(b[94], 254);
  EXPECT_EQ(b[95], 255);
}

TEST(PoseFrame, WrongSize) {
  const auto b = encode_pose(sample());
  expect_error(std::span(b).first(95), protocol_error::bad_frame_size,
               "pose: 95 bytes, expected 96");
  std::vector<uint8_t> longer(b.begin(), b.end());
  longer.push_back(0);
  expect_error(longer, protocol_error::bad_frame_size, "pose: 97 bytes, expected 96");
  expect_error({}, protocol_error::bad_frame_size, "pose: 0 bytes, expected 96");
}

TEST(PoseFrame, WrongKind) {
  auto b = encode_pose(sample());
  b[0] = 2;
  expect_error(b, protocol_error::bad_frame_kind, "pose.kind: 2, expected 1");
  // The kind is checked before the length: a short snapshot sent by a client is a kind error.
  const uint8_t snapshot_header[8] = {2, 0, 0, 0, 1, 0, 0, 0};
  expect_error(snapshot_header, protocol_error::bad_frame_kind, "pose.kind: 2, expected 1");
}

TEST(PoseFrame, ReservedFlagBits) {
  auto b = encode_pose(sample());
  b[1] = 0x87;
  expect_error(b, protocol_error::pose_invalid, "pose.flags: reserved bits set");
}

TEST(PoseFrame, NonFiniteValuesNameThePose) {
  const auto b = encode_pose(sample());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  expect_error(with_float(b, kLeft + 4, nan), protocol_error::pose_invalid,
               "pose.left.position: not finite");
  expect_error(with_float(b, kHead + 8, -inf), protocol_error::pose_invalid,
               "pose.head.position: not finite");
  expect_error(with_float(b, kHead + 24, inf), protocol_error::pose_invalid,
               "pose.head.rotation: not finite");
  expect_error(with_float(b, kRight + 12, nan), protocol_error::pose_invalid,
               "pose.right.rotation: not finite");
}

TEST(PoseFrame, UnnormalisedQuaternion) {
  PoseFrame p = sample();
  p.right.rotation = {0, 0, 0.6f * 1.02f, 0.8f * 1.02f};
  expect_error(encode_pose(p), protocol_error::pose_invalid,
               "pose.right.rotation: not a unit quaternion");
  p.right.rotation = {0, 0, 0, 0};
  expect_error(encode_pose(p), protocol_error::pose_invalid,
               "pose.right.rotation: not a unit quaternion");
  // The tolerance is configurable.
  p.right.rotation = {0, 0, 0.6f * 1.02f, 0.8f * 1.02f};
  EXPECT_TRUE(decode_pose(encode_pose(p), PoseLimits{50.0f, 0.05f}));
}

TEST(PoseFrame, RotationWithinToleranceIsNormalised) {
  PoseFrame p = sample();
  p.left.rotation = {0.6f * 1.005f, 0, 0, 0.8f * 1.005f};
  auto r = decode_pose(encode_pose(p));
  ASSERT_TRUE(r) << r.error().message;
  const Quat& q = r->left.rotation;
  EXPECT_NEAR(std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w), 1.0, 1e-6);
  EXPECT_NEAR(q.x, 0.6f, 1e-6);
}

TEST(PoseFrame, PositionRadius) {
  PoseFrame p = sample();
  p.head.position = {3.0f, 4.0f, 0.0f};  // 5 m from the origin
  EXPECT_TRUE(decode_pose(encode_pose(p), PoseLimits{5.0f, 0.01f}));
  expect_error(encode_pose(p), protocol_error::pose_invalid,
               "pose.head.position: farther from the room origin than the limit",
               PoseLimits{4.99f, 0.01f});
  p.head.position = {0, 1.6f, 0};
  p.right.position = {0, 0, -51.0f};
  expect_error(encode_pose(p), protocol_error::pose_invalid,
               "pose.right.position: farther from the room origin than the limit");
}

TEST(PoseFrame, PosesWithTheirFlagClearAreNotCheckedAndComeBackNeutral) {
  PoseFrame p = sample();
  p.flags = pose_head_valid;
  p.left.position = {std::numeric_limits<float>::quiet_NaN(), 0, 0};
  p.right.rotation = {0, 0, 0, 0};
  auto r = decode_pose(encode_pose(p));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->head_valid());
  EXPECT_FALSE(r->left_valid());
  EXPECT_FALSE(r->right_valid());
  EXPECT_EQ(r->left, DevicePose{});
  EXPECT_EQ(r->right, DevicePose{});
  EXPECT_EQ(r->head, p.head);
}

TEST(PoseFrame, DecodeDoesNotAllocate) {
  const auto b = encode_pose(sample());
  test::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    auto r = decode_pose(b);
    ASSERT_TRUE(r);
  }
  EXPECT_EQ(scope.count(), 0u);
}

TEST(PoseFrame, FrameKind) {
  const auto b = encode_pose(sample());
  EXPECT_EQ(frame_kind(b), static_cast<uint8_t>(FrameKind::pose));
  EXPECT_EQ(frame_kind({}), 0);
}

TEST(PoseFrame, SeqNewerWraps) {
  EXPECT_TRUE(seq_newer(2, 1));
  EXPECT_FALSE(seq_newer(1, 2));
  EXPECT_FALSE(seq_newer(7, 7));
  EXPECT_TRUE(seq_newer(0, 65535));
  EXPECT_TRUE(seq_newer(10, 65530));
  EXPECT_FALSE(seq_newer(65530, 10));
}

}  // namespace
}  // namespace embody::protocol
