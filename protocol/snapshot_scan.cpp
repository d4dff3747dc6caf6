#include <embody/protocol/snapshot_scan.hpp>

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
    case SnapshotFault::too_many_bones: {
      const std::string most = std::to_string(kMaxSnapshotBones);
      return make_error(protocol_error::bad_field,
                        entry_place(p.entry) + ".bone_count: " + value + ", at most " + most);
    }
    case SnapshotFault::trailing_bytes:
      return make_error(protocol_error::bad_frame_size,
                        "snapshot: " + value + " bytes after the last entry");
    case SnapshotFault::voice_truncated:
      return make_error(protocol_error::bad_frame_size, "snapshot.voice[" + std::to_string(p.entry) + "]: truncated");
    case SnapshotFault::voice_length:
      return make_error(protocol_error::bad_field, "snapshot.voice[" + std::to_string(p.entry) + "].length: " + value +
                                                       ", expected 1.." + std::to_string(kMaxVoicePayload));
  }
  return make_error(protocol_error::internal, "snapshot scan: no problem to report");
}

SnapshotSummary scan_snapshot(std::span<const uint8_t> frame, uint32_t self_id) {
  SnapshotSummary out;
  SnapshotHeader header;
  out.problem = walk_snapshot(
      frame, header,
      [&](const SnapshotEntryView& e) {
        if (!out.self_ack && e.id() == self_id) out.self_ack = e.ack_seq();
      },
      [&](const VoiceRecordView& r) {
        ++out.voice_records;
        out.voice_bytes += r.length();
        if (r.speaker() == self_id) ++out.own_voice_records;
      });
  out.tick = header.tick;
  out.count = header.count;
  return out;
}

}  // namespace embody::protocol
