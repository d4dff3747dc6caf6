// Pose frame, client to server (kind 1, 96 bytes, little-endian): header, then head, left and
// right controller poses, then grip/trigger bytes. Layout in PROTOCOL.md "Pose frame". With flag
// bit 3 (the "hands" extension, PROTOCOL.md 4.4) a 32-byte hands block follows: 128 bytes.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include <embody/protocol/hands_block.hpp>
#include <embody/protocol/limits.hpp>
#include <embody/protocol/protocol_error.hpp>
#include <embody/protocol/wire_types.hpp>

namespace embody::protocol {

inline constexpr size_t kPoseFrameSize = 96;
inline constexpr size_t kPoseFrameWithHandsSize = kPoseFrameSize + kHandsBlockSize;  // 128

enum PoseFlags : uint8_t {
  pose_head_valid = 1u << 0,
  pose_left_valid = 1u << 1,
  pose_right_valid = 1u << 2,
  pose_hands = 1u << 3,     // a hands block follows the 96 bytes (the frame is 128 bytes)
  pose_flags_known = 0x0f,  // bits 4-7 are reserved and must be zero in v1
};

// One device (the headset or a controller) as the wire carries it. The solver's own input is
// embody::TrackedPose (common/ik/solver.hpp), which the session fills from this one.
struct DevicePose {
  Vec3 position;  // metres, room space, Y up, glTF handedness
  Quat rotation;
  friend bool operator==(const DevicePose&, const DevicePose&) = default;
};

struct PoseFrame {
  uint8_t flags = 0;              // PoseFlags
  uint16_t seq = 0;               // wraps; echoed as ack_seq in snapshots
  uint32_t client_time_ms = 0;    // the client's clock, for its own latency measurements
  DevicePose head, left, right;  // a pose whose flag is clear decodes as origin + identity
  Buttons buttons;
  std::optional<HandsBlock> hands;  // decoded: present exactly when flag bit 3 is set

  bool head_valid() const { return flags & pose_head_valid; }
  bool left_valid() const { return flags & pose_left_valid; }
  bool right_valid() const { return flags & pose_right_valid; }
  friend bool operator==(const PoseFrame&, const PoseFrame&) = default;
};

// The kind byte of any binary frame; nullopt-like 0 for an empty frame.
inline uint8_t frame_kind(std::span<const uint8_t> frame) { return frame.empty() ? 0 : frame[0]; }

// Writes exactly kPoseFrameSize bytes: the frame without a hands block (pose.hands is not
// written, flags are). Values are written as given (no validation: a test or simulator may want
// to send a bad frame on purpose). Cannot fail.
void encode_pose(const PoseFrame& pose, std::span<uint8_t, kPoseFrameSize> out);
std::array<uint8_t, kPoseFrameSize> encode_pose(const PoseFrame& pose);
// Writes exactly kPoseFrameWithHandsSize bytes: the 96, with flag bit 3 set, then pose.hands (a
// default block, both hands untracked, when it has none). Values as given otherwise.
void encode_pose(const PoseFrame& pose, std::span<uint8_t, kPoseFrameWithHandsSize> out);
std::array<uint8_t, kPoseFrameWithHandsSize> encode_pose_with_hands(const PoseFrame& pose);

// Validates and decodes. Errors, each message naming the field ("pose.left.rotation: ..."):
//   bad_frame_kind (first byte != 1, checked first), bad_frame_size (length != 96, or != 128
//   when flag bit 3 is set), pose_invalid (reserved flag bits, non-finite value, |q| off 1 by
//   more than the tolerance, position farther than max_radius, then the hands block's version
//   and reserved bits). Rotations of valid poses are returned normalised; poses whose flag is
//   clear are not checked and come back as origin + identity. Does not allocate on success.
Result<PoseFrame> decode_pose(std::span<const uint8_t> frame, const PoseLimits& limits = {});

// Serial-number order for the wrapping u16 seq (RFC 1982): true when a is newer than b.
inline bool seq_newer(uint16_t a, uint16_t b) {
  return a != b && static_cast<uint16_t>(a - b) < 0x8000;
}

}  // namespace embody::protocol
