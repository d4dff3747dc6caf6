#include "snapshot_frame.hpp"

#include <string>

#include "byte_io.hpp"
#include "quat_pack.hpp"

namespace embody::protocol {
namespace {

// Entry field offsets (PROTOCOL.md "Snapshot frame").
constexpr size_t kId = 0, kAck = 4, kBoneCount = 6, kFlags = 7, kRootPos = 8, kRootRot = 20,
                 kScale = 24, kHips = 28, kBones = 40;

Error writer_error(std::string what) {
  return make_error(protocol_error::internal, "snapshot writer: " + std::move(what));
}

void put_vec3(uint8_t* p, const Vec3& v) {
  le::put_f32(p, v.x);
  le::put_f32(p + 4, v.y);
  le::put_f32(p + 8, v.z);
}

Vec3 get_vec3(const uint8_t* p) { return {le::get_f32(p), le::get_f32(p + 4), le::get_f32(p + 8)}; }

std::string entry_place(size_t i) { return "snapshot.entries[" + std::to_string(i) + "]"; }

}  // namespace

void SnapshotWriter::reset(std::span<uint8_t> buffer) {
  buffer_ = buffer;
  used_ = expected_ = added_ = 0;
  open_ = false;
}

Result<void> SnapshotWriter::begin(uint32_t tick, size_t count) {
  open_ = false;
  if (count > kMaxSnapshotAvatars) return writer_error("more than 65535 avatars");
  if (buffer_.size() < kSnapshotHeaderSize) return writer_error("buffer smaller than the header");
  uint8_t* p = buffer_.data();
  le::put_u8(p + 0, static_cast<uint8_t>(FrameKind::snapshot));
  le::put_u8(p + 1, 0);
  le::put_u16(p + 2, static_cast<uint16_t>(count));
  le::put_u32(p + 4, tick);
  used_ = kSnapshotHeaderSize;
  expected_ = count;
  added_ = 0;
  open_ = true;
  return {};
}

Result<void> SnapshotWriter::add(const SnapshotEntry& e) {
  if (!open_) return writer_error("add before begin");
  if (added_ == expected_) return writer_error("more entries than begin's count");
  if (e.bone_count > kMaxSnapshotBones) return writer_error("bone_count over 21");
  const size_t size = snapshot_entry_size(e.bone_count);
  if (buffer_.size() - used_ < size) return writer_error("buffer full");
  uint8_t* p = buffer_.data() + used_;
  le::put_u32(p + kId, e.id);
  le::put_u16(p + kAck, e.ack_seq);
  le::put_u8(p + kBoneCount, e.bone_count);
  le::put_u8(p + kFlags, e.flags);
  put_vec3(p + kRootPos, e.root_position);
  le::put_u32(p + kRootRot, pack_quat(e.root_rotation));
  le::put_f32(p + kScale, e.scale);
  put_vec3(p + kHips, e.hips_translation);
  uint8_t* b = p + kBones;
  for (size_t i = 0; i < e.bone_count; ++i, b += 4) le::put_u32(b, pack_quat(e.bones[i]));
  le::put_u8(b + 0, e.buttons.left_grip);
  le::put_u8(b + 1, e.buttons.left_trigger);
  le::put_u8(b + 2, e.buttons.right_grip);
  le::put_u8(b + 3, e.buttons.right_trigger);
  used_ += size;
  ++added_;
  return {};
}

Result<std::span<const uint8_t>> SnapshotWriter::finish() {
  if (!open_) return writer_error("finish before begin");
  if (added_ != expected_)
    return writer_error(std::to_string(added_) + " entries added, begin said " +
                        std::to_string(expected_));
  open_ = false;
  return std::span<const uint8_t>(buffer_.data(), used_);
}

Result<void> decode_snapshot(std::span<const uint8_t> frame, Snapshot& out) {
  if (!frame.empty() && frame[0] != static_cast<uint8_t>(FrameKind::snapshot))
    return make_error(protocol_error::bad_frame_kind,
                      "snapshot.kind: " + std::to_string(frame[0]) + ", expected 2");
  if (frame.size() < kSnapshotHeaderSize)
    return make_error(protocol_error::bad_frame_size, "snapshot: " + std::to_string(frame.size()) +
                                                          " bytes, shorter than the header");
  const uint8_t* p = frame.data();
  if (p[1] != 0) return make_error(protocol_error::bad_field, "snapshot.reserved: not zero");
  const size_t count = le::get_u16(p + 2);
  out.tick = le::get_u32(p + 4);
  out.entries.resize(count);
  size_t at = kSnapshotHeaderSize;
  for (size_t i = 0; i < count; ++i) {
    if (frame.size() - at < kSnapshotEntryFixedSize)
      return make_error(protocol_error::bad_frame_size, entry_place(i) + ": truncated");
    const uint8_t* q = p + at;
    SnapshotEntry& e = out.entries[i];
    e.bone_count = le::get_u8(q + kBoneCount);
    if (e.bone_count > kMaxSnapshotBones)
      return make_error(
          protocol_error::bad_field,
          entry_place(i) + ".bone_count: " + std::to_string(e.bone_count) + ", at most 21");
    if (frame.size() - at < snapshot_entry_size(e.bone_count))
      return make_error(protocol_error::bad_frame_size, entry_place(i) + ": truncated");
    e.id = le::get_u32(q + kId);
    e.ack_seq = le::get_u16(q + kAck);
    e.flags = le::get_u8(q + kFlags);
    e.root_position = get_vec3(q + kRootPos);
    e.root_rotation = unpack_quat(le::get_u32(q + kRootRot));
    e.scale = le::get_f32(q + kScale);
    e.hips_translation = get_vec3(q + kHips);
    const uint8_t* b = q + kBones;
    for (size_t k = 0; k < e.bone_count; ++k, b += 4) e.bones[k] = unpack_quat(le::get_u32(b));
    for (size_t k = e.bone_count; k < kMaxSnapshotBones; ++k) e.bones[k] = Quat{};
    e.buttons = {b[0], b[1], b[2], b[3]};
    at += snapshot_entry_size(e.bone_count);
  }
  if (at != frame.size())
    return make_error(
        protocol_error::bad_frame_size,
        "snapshot: " + std::to_string(frame.size() - at) + " bytes after the last entry");
  return {};
}

Result<Snapshot> decode_snapshot(std::span<const uint8_t> frame) {
  Snapshot out;
  if (auto r = decode_snapshot(frame, out); !r) return r.error();
  return out;
}

}  // namespace embody::protocol
