// A walk over a snapshot frame that checks its layout in place: no decode, no allocation.
//
// decode_snapshot (snapshot_frame.cpp) walks with walk_snapshot, so the two cannot disagree on
// which frames are valid or on the error a bad one gets. The load simulator (tests/sim) scans every
// snapshot its users receive with scan_snapshot: it needs the layout checked and its own ack_seq,
// thousands of times a second, not the unpacked rotations of every avatar.
// Layout: PROTOCOL.md "Snapshot frame" (4.2), constants in snapshot_frame.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include <embody/protocol/byte_io.hpp>
#include <embody/protocol/protocol_error.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include <embody/protocol/voice_frame.hpp>

namespace embody::protocol {

// What is wrong with a frame. The checks run in this order and the walk stops at the first.
enum class SnapshotFault : uint8_t {
  none,
  wrong_kind,       // first byte not 2 (checked first, even in a frame shorter than the header)
  short_header,     // fewer than kSnapshotHeaderSize bytes
  reserved_set,     // the header's reserved byte is not zero
  entry_truncated,  // the frame ends inside entry `entry`
  too_many_bones,   // entry `entry` says bone_count > kMaxSnapshotBones
  trailing_bytes,   // bytes after the last entry (a frame without the voice flag)
  voice_truncated,  // the frame ends inside voice record `entry`
  voice_length,     // voice record `entry` says a length of `value`, outside 1..504
};

struct SnapshotProblem {
  SnapshotFault fault = SnapshotFault::none;
  size_t entry = 0;  // entry_truncated, too_many_bones: which entry
  size_t value = 0;  // wrong_kind: the kind byte; short_header: the frame's size;
                     // too_many_bones: the bone_count; trailing_bytes: how many bytes
  explicit operator bool() const { return fault != SnapshotFault::none; }
};

// decode_snapshot's error for `problem` ("snapshot.entries[3]: truncated"). Builds a message: for
// the error path only.
Error to_error(const SnapshotProblem& problem);

// One entry, in place in its frame. walk_snapshot hands out only whole entries whose bone_count
// is valid, so every accessor reads inside the frame.
class SnapshotEntryView {
 public:
  SnapshotEntryView() = default;
  SnapshotEntryView(const uint8_t* bytes, size_t index) : p_(bytes), index_(index) {}

  size_t index() const { return index_; }
  const uint8_t* data() const { return p_; }
  uint32_t id() const { return le::get_u32(p_ + snapshot_entry_offset::id); }
  uint16_t ack_seq() const { return le::get_u16(p_ + snapshot_entry_offset::ack_seq); }
  uint8_t bone_count() const { return le::get_u8(p_ + snapshot_entry_offset::bone_count); }
  uint8_t flags() const { return le::get_u8(p_ + snapshot_entry_offset::flags); }
  bool extended() const { return flags() & entry_extended; }
  size_t size() const { return snapshot_entry_size(bone_count(), extended()); }

 private:
  const uint8_t* p_ = nullptr;
  size_t index_ = 0;
};

struct SnapshotHeader {
  uint32_t tick = 0;
  size_t count = 0;    // avatar_count
  bool voice = false;  // the header's voice flag: voice records follow the entries (PROTOCOL.md 4.5)
};

// One voice record, in place in its frame (walk_snapshot hands out only whole ones).
class VoiceRecordView {
 public:
  VoiceRecordView(const uint8_t* bytes, size_t index) : p_(bytes), index_(index) {}
  size_t index() const { return index_; }
  uint32_t speaker() const { return le::get_u32(p_ + voice_record_offset::speaker); }
  uint16_t seq() const { return le::get_u16(p_ + voice_record_offset::seq); }
  uint16_t length() const { return le::get_u16(p_ + voice_record_offset::length); }
  uint32_t capture_ms() const { return le::get_u32(p_ + voice_record_offset::capture_ms); }
  std::span<const uint8_t> payload() const { return {p_ + voice_record_offset::payload, length()}; }
  size_t size() const { return voice_record_size(length()); }

 private:
  const uint8_t* p_;
  size_t index_;
};

struct NoVoiceRecords {
  void operator()(const VoiceRecordView&) const {}
};

// Checks `frame`'s layout and calls on_entry(const SnapshotEntryView&) for each entry, in order, as
// far as the frame is valid: the header is checked first, then each entry before it is handed out,
// then what follows the last: nothing, or with the header's voice flag whole voice records, each
// handed to on_voice(const VoiceRecordView&) once checked. `header` is filled once the header is
// valid. Returns the first problem, or none. A template so that the walk is inlined into its two
// callers (decode_snapshot, scan_snapshot): out of line, the simulator's scan took three times as
// long.
template <class OnEntry, class OnVoice = NoVoiceRecords>
SnapshotProblem walk_snapshot(std::span<const uint8_t> frame, SnapshotHeader& header,
                              OnEntry&& on_entry, OnVoice&& on_voice = {}) {
  const uint8_t* p = frame.data();
  const size_t n = frame.size();
  // The kind first: a frame of another kind is named as such whatever its length.
  if (n > 0 && p[snapshot_header_offset::kind] != static_cast<uint8_t>(FrameKind::snapshot))
    return {SnapshotFault::wrong_kind, 0, p[snapshot_header_offset::kind]};
  if (n < kSnapshotHeaderSize) return {SnapshotFault::short_header, 0, n};
  const uint8_t header_flags = p[snapshot_header_offset::reserved];
  if (header_flags & ~kSnapshotVoiceFlag) return {SnapshotFault::reserved_set, 0, 0};
  header.voice = header_flags & kSnapshotVoiceFlag;
  header.count = le::get_u16(p + snapshot_header_offset::avatar_count);
  header.tick = le::get_u32(p + snapshot_header_offset::tick);
  size_t at = kSnapshotHeaderSize;  // where entry i starts
  for (size_t i = 0; i < header.count; ++i) {
    // The fixed part first: bone_count sits inside it, and it says how long the entry is.
    const size_t left = n - at;
    if (left < kSnapshotEntryFixedSize) return {SnapshotFault::entry_truncated, i, 0};
    const uint8_t bones = le::get_u8(p + at + snapshot_entry_offset::bone_count);
    if (bones > kMaxSnapshotBones) return {SnapshotFault::too_many_bones, i, bones};
    const bool extended = le::get_u8(p + at + snapshot_entry_offset::flags) & entry_extended;
    const size_t size = snapshot_entry_size(bones, extended);
    if (left < size) return {SnapshotFault::entry_truncated, i, 0};
    on_entry(SnapshotEntryView(p + at, i));
    at += size;
  }
  if (!header.voice) {
    if (at != n) return {SnapshotFault::trailing_bytes, header.count, n - at};
    return {};
  }
  for (size_t i = 0; at != n; ++i) {
    if (n - at < kVoiceRecordHeaderSize) return {SnapshotFault::voice_truncated, i, 0};
    const size_t length = le::get_u16(p + at + voice_record_offset::length);
    if (length == 0 || length > kMaxVoicePayload) return {SnapshotFault::voice_length, i, length};
    if (n - at < voice_record_size(length)) return {SnapshotFault::voice_truncated, i, 0};
    on_voice(VoiceRecordView(p + at, i));
    at += voice_record_size(length);
  }
  return {};
}

// What the simulator asks of every snapshot: is it valid, its tick, and the ack_seq of the
// recipient's own entry.
struct SnapshotSummary {
  SnapshotProblem problem;
  uint32_t tick = 0;
  size_t count = 0;
  std::optional<uint16_t> self_ack;  // of the first entry whose id is self_id; none: no such entry
  size_t voice_records = 0;          // voice records after the entries
  size_t voice_bytes = 0;            // their audio bytes
  size_t own_voice_records = 0;      // of them, records whose speaker is self_id (never sent)
};
SnapshotSummary scan_snapshot(std::span<const uint8_t> frame, uint32_t self_id);

}  // namespace embody::protocol
