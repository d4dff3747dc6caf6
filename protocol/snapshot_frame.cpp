#include <embody/protocol/snapshot_frame.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include <embody/protocol/byte_io.hpp>
#include <embody/protocol/quat_pack.hpp>
#include <embody/protocol/snapshot_scan.hpp>

namespace embody::protocol {
namespace {

// Entry field offsets (PROTOCOL.md "Snapshot frame", 4.2).
namespace off = snapshot_entry_offset;
namespace ext = snapshot_extension_offset;

Error writer_error(std::string what) {
  return make_error(protocol_error::internal, "snapshot writer: " + std::move(what));
}

void put_vec3(uint8_t* p, const Vec3& v) {
  le::put_f32(p, v.x);
  le::put_f32(p + 4, v.y);
  le::put_f32(p + 8, v.z);
}

Vec3 get_vec3(const uint8_t* p) { return {le::get_f32(p), le::get_f32(p + 4), le::get_f32(p + 8)}; }

// walk_snapshot has checked that the entry is whole and its bone_count at most 21.
void decode_entry(const SnapshotEntryView& v, SnapshotEntry& e) {
  const uint8_t* q = v.data();
  e.id = v.id();
  e.ack_seq = v.ack_seq();
  e.bone_count = v.bone_count();
  e.flags = v.flags();
  e.root_position = get_vec3(q + off::root_position);
  e.root_rotation = unpack_quat(le::get_u32(q + off::root_rotation));
  e.scale = le::get_f32(q + off::scale);
  e.hips_translation = get_vec3(q + off::hips_translation);
  const uint8_t* b = q + off::bones;
  for (size_t k = 0; k < e.bone_count; ++k, b += 4) e.bones[k] = unpack_quat(le::get_u32(b));
  for (size_t k = e.bone_count; k < kMaxSnapshotBones; ++k) e.bones[k] = Quat{};
  e.buttons = {b[0], b[1], b[2], b[3]};
  b += 4;
  if (e.extended()) {
    e.arm_stretch = {decode_arm_stretch(le::get_u16(b + ext::arm_stretch_left)),
                     decode_arm_stretch(le::get_u16(b + ext::arm_stretch_right))};
    e.hands = get_hands(b + ext::hands);
  } else {
    e.arm_stretch = {1.0f, 1.0f};
    e.hands = HandsBlock{};
  }
}

void put_extension(uint8_t* p, const SnapshotEntry& e) {
  le::put_u16(p + ext::arm_stretch_left, encode_arm_stretch(e.arm_stretch[0]));
  le::put_u16(p + ext::arm_stretch_right, encode_arm_stretch(e.arm_stretch[1]));
  put_hands(p + ext::hands, e.hands);
}

}  // namespace

uint16_t encode_arm_stretch(float factor) {
  if (!std::isfinite(factor)) factor = 1.0f;
  // In double, as the JS codec computes: f x 32768 is exact, so both round the same value.
  const double v = std::round(static_cast<double>(factor) * kArmStretchUnit);
  return static_cast<uint16_t>(std::clamp(v, 0.0, 65535.0));
}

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
  le::put_u8(p + snapshot_header_offset::kind, static_cast<uint8_t>(FrameKind::snapshot));
  le::put_u8(p + snapshot_header_offset::reserved, 0);
  le::put_u16(p + snapshot_header_offset::avatar_count, static_cast<uint16_t>(count));
  le::put_u32(p + snapshot_header_offset::tick, tick);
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
  const size_t size = snapshot_entry_size(e.bone_count, e.extended());
  if (buffer_.size() - used_ < size) return writer_error("buffer full");
  uint8_t* p = buffer_.data() + used_;
  le::put_u32(p + off::id, e.id);
  le::put_u16(p + off::ack_seq, e.ack_seq);
  le::put_u8(p + off::bone_count, e.bone_count);
  le::put_u8(p + off::flags, e.flags);
  put_vec3(p + off::root_position, e.root_position);
  le::put_u32(p + off::root_rotation, pack_quat(e.root_rotation));
  le::put_f32(p + off::scale, e.scale);
  put_vec3(p + off::hips_translation, e.hips_translation);
  uint8_t* b = p + off::bones;
  for (size_t i = 0; i < e.bone_count; ++i, b += 4) le::put_u32(b, pack_quat(e.bones[i]));
  le::put_u8(b + 0, e.buttons.left_grip);
  le::put_u8(b + 1, e.buttons.left_trigger);
  le::put_u8(b + 2, e.buttons.right_grip);
  le::put_u8(b + 3, e.buttons.right_trigger);
  if (e.extended()) put_extension(b + 4, e);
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

std::vector<uint8_t> with_voice_records(std::span<const uint8_t> snapshot, std::span<const VoiceRecord> records) {
  std::vector<uint8_t> out(snapshot.begin(), snapshot.end());
  if (out.size() > snapshot_header_offset::reserved) out[snapshot_header_offset::reserved] |= kSnapshotVoiceFlag;
  for (const auto& r : records) {
    const size_t at = out.size();
    out.resize(at + voice_record_size(r.data.size()));
    put_voice_record(out.data() + at, r.speaker, VoiceFrame{0, r.seq, r.capture_ms, r.data});
  }
  return out;
}

Result<void> decode_snapshot(std::span<const uint8_t> frame, Snapshot& out) {
  SnapshotHeader header;
  size_t voice_count = 0;
  const SnapshotProblem problem = walk_snapshot(frame, header, [&](const SnapshotEntryView& v) {
    // Sized at the first entry (the header is valid by then): to the count, but never to more
    // entries than the frame's bytes can hold, so that a count of 65535 in a short frame fails
    // as truncated without making room for 65535 entries first.
    if (v.index() == 0) {
      const size_t fits = (frame.size() - kSnapshotHeaderSize) / kSnapshotEntryFixedSize;
      out.entries.resize(std::min(header.count, fits));
    }
    decode_entry(v, out.entries[v.index()]);
  }, [&](const VoiceRecordView& r) {
    if (out.voice.size() <= voice_count) out.voice.emplace_back();
    VoiceRecord& rec = out.voice[voice_count++];
    rec.speaker = r.speaker();
    rec.seq = r.seq();
    rec.capture_ms = r.capture_ms();
    rec.data.assign(r.payload().begin(), r.payload().end());
  });
  out.voice.resize(voice_count);
  if (problem) return to_error(problem);
  out.tick = header.tick;
  out.entries.resize(header.count);  // only changes anything for a room without avatars
  return {};
}

Result<Snapshot> decode_snapshot(std::span<const uint8_t> frame) {
  Snapshot out;
  if (auto r = decode_snapshot(frame, out); !r) return r.error();
  return out;
}

}  // namespace embody::protocol
