#include <embody/protocol/pose_frame.hpp>

#include <cmath>
#include <string>

#include <embody/protocol/byte_io.hpp>

namespace embody::protocol {
namespace {

// Byte offsets (PROTOCOL.md "Pose frame").
constexpr size_t kHeadOffset = 8;
constexpr size_t kPoseStride = 28;  // 3 x f32 position + 4 x f32 rotation
constexpr size_t kButtonsOffset = kHeadOffset + 3 * kPoseStride;  // 92
static_assert(kButtonsOffset + 4 == kPoseFrameSize);

void put_pose(uint8_t* p, const DevicePose& t) {
  le::put_f32(p + 0, t.position.x);
  le::put_f32(p + 4, t.position.y);
  le::put_f32(p + 8, t.position.z);
  le::put_f32(p + 12, t.rotation.x);
  le::put_f32(p + 16, t.rotation.y);
  le::put_f32(p + 20, t.rotation.z);
  le::put_f32(p + 24, t.rotation.w);
}

DevicePose get_pose(const uint8_t* p) {
  return {{le::get_f32(p + 0), le::get_f32(p + 4), le::get_f32(p + 8)},
          {le::get_f32(p + 12), le::get_f32(p + 16), le::get_f32(p + 20), le::get_f32(p + 24)}};
}

// Checks one valid tracked pose and normalises its rotation. Returns false with `why` set.
bool check_pose(DevicePose& t, const PoseLimits& limits, const char*& why) {
  const Vec3& p = t.position;
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
    why = "position: not finite";
    return false;
  }
  Quat& q = t.rotation;
  if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z) || !std::isfinite(q.w)) {
    why = "rotation: not finite";
    return false;
  }
  const double r2 = double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z;
  if (r2 > double(limits.max_radius) * limits.max_radius) {
    why = "position: farther from the room origin than the limit";
    return false;
  }
  const double n =
      std::sqrt(double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w);
  if (std::fabs(n - 1.0) > limits.quat_norm_tolerance) {
    why = "rotation: not a unit quaternion";
    return false;
  }
  q = {float(q.x / n), float(q.y / n), float(q.z / n), float(q.w / n)};
  return true;
}

// The frame's expected length from its flags (bit 3: a hands block follows), and the message of a
// frame of another length.
Error size_error(size_t got, bool hands) {
  std::string m = "pose: " + std::to_string(got) + " bytes, expected ";
  m += hands ? std::to_string(kPoseFrameWithHandsSize) + " (hands block flagged)"
             : std::to_string(kPoseFrameSize);
  return make_error(protocol_error::bad_frame_size, std::move(m));
}

}  // namespace

void encode_pose(const PoseFrame& pose, std::span<uint8_t, kPoseFrameSize> out) {
  uint8_t* p = out.data();
  le::put_u8(p + 0, static_cast<uint8_t>(FrameKind::pose));
  le::put_u8(p + 1, pose.flags);
  le::put_u16(p + 2, pose.seq);
  le::put_u32(p + 4, pose.client_time_ms);
  put_pose(p + kHeadOffset, pose.head);
  put_pose(p + kHeadOffset + kPoseStride, pose.left);
  put_pose(p + kHeadOffset + 2 * kPoseStride, pose.right);
  le::put_u8(p + kButtonsOffset + 0, pose.buttons.left_grip);
  le::put_u8(p + kButtonsOffset + 1, pose.buttons.left_trigger);
  le::put_u8(p + kButtonsOffset + 2, pose.buttons.right_grip);
  le::put_u8(p + kButtonsOffset + 3, pose.buttons.right_trigger);
}

std::array<uint8_t, kPoseFrameSize> encode_pose(const PoseFrame& pose) {
  std::array<uint8_t, kPoseFrameSize> out{};
  encode_pose(pose, std::span<uint8_t, kPoseFrameSize>(out));
  return out;
}

void encode_pose(const PoseFrame& pose, std::span<uint8_t, kPoseFrameWithHandsSize> out) {
  encode_pose(pose, out.first<kPoseFrameSize>());
  le::put_u8(out.data() + 1, pose.flags | pose_hands);
  put_hands(out.data() + kPoseFrameSize, pose.hands.value_or(HandsBlock{}));
}

std::array<uint8_t, kPoseFrameWithHandsSize> encode_pose_with_hands(const PoseFrame& pose) {
  std::array<uint8_t, kPoseFrameWithHandsSize> out{};
  encode_pose(pose, std::span<uint8_t, kPoseFrameWithHandsSize>(out));
  return out;
}

Result<PoseFrame> decode_pose(std::span<const uint8_t> frame, const PoseLimits& limits) {
  // Kind before length: a frame of another kind is reported as that, whatever its size.
  if (!frame.empty() && frame[0] != static_cast<uint8_t>(FrameKind::pose))
    return make_error(protocol_error::bad_frame_kind,
                      "pose.kind: " + std::to_string(frame[0]) + ", expected 1");
  // The length follows from flag bit 3; a frame too short to have flags is measured against 96.
  const bool hands = frame.size() > 1 && (frame[1] & pose_hands);
  if (frame.size() != (hands ? kPoseFrameWithHandsSize : kPoseFrameSize))
    return size_error(frame.size(), hands);
  const uint8_t* p = frame.data();
  PoseFrame out;
  out.flags = le::get_u8(p + 1);
  if (out.flags & ~pose_flags_known)
    return make_error(protocol_error::pose_invalid, "pose.flags: reserved bits set");
  out.seq = le::get_u16(p + 2);
  out.client_time_ms = le::get_u32(p + 4);

  struct Slot {
    const char* name;
    uint8_t bit;
    DevicePose* pose;
  };
  const Slot slots[3] = {{"head", pose_head_valid, &out.head},
                         {"left", pose_left_valid, &out.left},
                         {"right", pose_right_valid, &out.right}};
  for (size_t i = 0; i < 3; ++i) {
    if (!(out.flags & slots[i].bit)) continue;  // stays origin + identity
    *slots[i].pose = get_pose(p + kHeadOffset + i * kPoseStride);
    const char* why = nullptr;
    if (!check_pose(*slots[i].pose, limits, why))
      return make_error(protocol_error::pose_invalid,
                        std::string("pose.") + slots[i].name + "." + why);
  }
  out.buttons = {le::get_u8(p + kButtonsOffset + 0), le::get_u8(p + kButtonsOffset + 1),
                 le::get_u8(p + kButtonsOffset + 2), le::get_u8(p + kButtonsOffset + 3)};
  if (hands) {
    out.hands = get_hands(p + kPoseFrameSize);
    if (auto e = check_hands(*out.hands)) return std::move(*e);
  }
  return out;
}

}  // namespace embody::protocol
