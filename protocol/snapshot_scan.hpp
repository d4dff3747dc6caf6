// A walk over a snapshot frame that checks its layout in place: no decode, no allocation.
//
// decode_snapshot (snapshot_frame.cpp) walks with SnapshotScanner, so the two cannot disagree on
// which frames are valid or on the error a bad one gets. The load simulator (tests/sim) scans every
// snapshot its users receive with scan_snapshot: it needs the layout checked and its own ack_seq,
// thousands of times a second, not the unpacked rotations of every avatar.
// Layout: PROTOCOL.md "Snapshot frame" (4.2), constants in snapshot_frame.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "byte_io.hpp"
#include "protocol_error.hpp"
#include "snapshot_frame.hpp"

namespace embody::protocol {

// What is wrong with a frame. The checks run in this order and the walk stops at the first.
enum class SnapshotFault : uint8_t {
  none,
  wrong_kind,       // first byte not 2 (checked first, even in a frame shorter than the header)
  short_header,     // fewer than kSnapshotHeaderSize bytes
  reserved_set,     // the header's reserved byte is not zero
  entry_truncated,  // the frame ends inside entry `entry`
  too_many_bones,   // entry `entry` says bone_count > kMaxSnapshotBones
  trailing_bytes,   // bytes after the last entry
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

// One entry, in place in its frame. The scanner hands out only whole entries whose bone_count is
// valid, so every accessor reads inside the frame.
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
  size_t size() const { return snapshot_entry_size(bone_count()); }

 private:
  const uint8_t* p_ = nullptr;
  size_t index_ = 0;
};

// Entry by entry:
//   SnapshotScanner scan(frame);
//   for (SnapshotEntryView e; scan.next(e);) use(e);
//   if (scan.problem()) reject(to_error(scan.problem()));
// The loop must run until next() returns false: that last call checks that no byte follows the
// last entry.
class SnapshotScanner {
 public:
  explicit SnapshotScanner(std::span<const uint8_t> frame);  // checks the header

  // The next entry if the frame holds all of it and its bone_count is valid. False after the last
  // entry (then a byte left over is a problem) or at the first problem.
  bool next(SnapshotEntryView& entry);

  const SnapshotProblem& problem() const { return problem_; }
  bool done() const { return finished_ && !problem_; }  // every entry walked, the frame valid
  uint32_t tick() const { return tick_; }               // the header's (0 if it is bad)
  size_t count() const { return count_; }               // avatar_count (0 if the header is bad)

 private:
  bool fail(SnapshotFault fault, size_t value);

  std::span<const uint8_t> frame_;
  size_t count_ = 0;
  size_t next_index_ = 0;
  size_t at_ = kSnapshotHeaderSize;  // where the next entry starts
  uint32_t tick_ = 0;
  bool finished_ = false;
  SnapshotProblem problem_;
};

// What the simulator asks of every snapshot: is it valid, its tick, and the ack_seq of the
// recipient's own entry.
struct SnapshotSummary {
  SnapshotProblem problem;
  uint32_t tick = 0;
  size_t count = 0;
  std::optional<uint16_t> self_ack;  // of the first entry whose id is self_id; none: no such entry
};
SnapshotSummary scan_snapshot(std::span<const uint8_t> frame, uint32_t self_id);

}  // namespace embody::protocol
