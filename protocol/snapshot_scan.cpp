#include "snapshot_scan.hpp"

#include <string>

namespace embody::protocol {
namespace {

std::string entry_place(size_t i) { return "snapshot.entries[" + std::to_string(i) + "]"; }

}  // namespace

Error to_error(const SnapshotProblem& p) {
  const std::string value = std::to_string(p.value);
  switch (p.fault) {
    case SnapshotFault::none:
      break;
    case SnapshotFault::wrong_kind:
      return make_error(protocol_error::bad_frame_kind, "snapshot.kind: " + value + ", expected 2");
    case SnapshotFault::short_header:
      return make_error(protocol_error::bad_frame_size,
                        "snapshot: " + value + " bytes, shorter than the header");
    case SnapshotFault::reserved_set:
      return make_error(protocol_error::bad_field, "snapshot.reserved: not zero");
    case SnapshotFault::entry_truncated:
      return make_error(protocol_error::bad_frame_size, entry_place(p.entry) + ": truncated");
    case SnapshotFault::too_many_bones:
      return make_error(protocol_error::bad_field,
                        entry_place(p.entry) + ".bone_count: " + value + ", at most " +
                            std::to_string(kMaxSnapshotBones));
    case SnapshotFault::trailing_bytes:
      return make_error(protocol_error::bad_frame_size,
                        "snapshot: " + value + " bytes after the last entry");
  }
  return make_error(protocol_error::internal, "snapshot scan: no problem to report");
}

SnapshotScanner::SnapshotScanner(std::span<const uint8_t> frame) : frame_(frame) {
  // The kind first: a frame of another kind is named as such whatever its length.
  if (!frame.empty() && frame[snapshot_header_offset::kind] !=
                            static_cast<uint8_t>(FrameKind::snapshot)) {
    fail(SnapshotFault::wrong_kind, frame[snapshot_header_offset::kind]);
    return;
  }
  if (frame.size() < kSnapshotHeaderSize) {
    fail(SnapshotFault::short_header, frame.size());
    return;
  }
  if (frame[snapshot_header_offset::reserved] != 0) {
    fail(SnapshotFault::reserved_set, 0);
    return;
  }
  count_ = le::get_u16(frame.data() + snapshot_header_offset::avatar_count);
  tick_ = le::get_u32(frame.data() + snapshot_header_offset::tick);
}

bool SnapshotScanner::fail(SnapshotFault fault, size_t value) {
  problem_ = {fault, next_index_, value};
  finished_ = true;
  return false;
}

bool SnapshotScanner::next(SnapshotEntryView& entry) {
  if (finished_) return false;
  if (next_index_ == count_) {
    finished_ = true;
    if (at_ != frame_.size()) return fail(SnapshotFault::trailing_bytes, frame_.size() - at_);
    return false;
  }
  // The fixed part first: bone_count sits inside it, and it says how long the entry is.
  const size_t left = frame_.size() - at_;
  if (left < kSnapshotEntryFixedSize) return fail(SnapshotFault::entry_truncated, 0);
  const uint8_t bones = le::get_u8(frame_.data() + at_ + snapshot_entry_offset::bone_count);
  if (bones > kMaxSnapshotBones) return fail(SnapshotFault::too_many_bones, bones);
  const size_t size = snapshot_entry_size(bones);
  if (left < size) return fail(SnapshotFault::entry_truncated, 0);
  entry = SnapshotEntryView(frame_.data() + at_, next_index_);
  at_ += size;
  ++next_index_;
  return true;
}

SnapshotSummary scan_snapshot(std::span<const uint8_t> frame, uint32_t self_id) {
  SnapshotScanner scan(frame);
  SnapshotSummary out;
  for (SnapshotEntryView e; scan.next(e);)
    if (!out.self_ack && e.id() == self_id) out.self_ack = e.ack_seq();
  out.problem = scan.problem();
  out.tick = scan.tick();
  out.count = scan.count();
  return out;
}

}  // namespace embody::protocol
