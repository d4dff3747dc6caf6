// What one recipient is sent of a tick's snapshot buffer, as slices of it: no copy, no encoding.
// A session without "voice", or with no one else's voice this tick, gets the snapshot as it is.
// A session with "voice" gets the header with the voice flag, the entries, and the voice records
// of everyone but itself: the records before its own run and those after it (PROTOCOL.md 4.5).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "rooms/snapshot_pool.hpp"

namespace embody::server {

struct SnapshotParts {
  std::array<std::span<const uint8_t>, 4> parts;
  size_t count = 0;
  size_t voice_records = 0;  // records this recipient is sent
  size_t voice_bytes = 0;    // their packets' bytes

  std::span<const std::span<const uint8_t>> used() const { return {parts.data(), count}; }
};

// What of a buffer's voice is not the recipient's own: how many records and packet bytes, and
// the recipient's own run (null: it did not speak this tick).
struct OthersVoice {
  size_t records = 0, bytes = 0;
  const VoiceRun* own = nullptr;
};

inline OthersVoice others_voice(const SnapshotBuffer& b, uint32_t recipient) {
  OthersVoice out;
  for (const VoiceRun& run : b.runs()) {
    if (run.speaker == recipient) {
      out.own = &run;
      continue;
    }
    out.records += run.records;
    out.bytes += run.payload_bytes;
  }
  return out;
}

inline SnapshotParts snapshot_parts(const SnapshotBuffer& b, uint32_t recipient, bool wants_voice) {
  SnapshotParts out;
  const uint8_t* p = b.data();
  const OthersVoice others = wants_voice ? others_voice(b, recipient) : OthersVoice{};
  const VoiceRun* own = others.own;
  out.voice_records = others.records;
  out.voice_bytes = others.bytes;
  if (out.voice_records == 0) {
    out.parts[out.count++] = {p, b.size()};
    return out;
  }
  constexpr size_t header = protocol::kSnapshotHeaderSize;
  out.parts[out.count++] = {b.voice_header(), header};
  out.parts[out.count++] = {p + header, b.size() - header};
  const uint8_t* section = p + b.size();
  const size_t section_bytes = b.voice_end() - b.size();
  if (!own) {
    out.parts[out.count++] = {section, section_bytes};
    return out;
  }
  if (own->begin > 0) out.parts[out.count++] = {section, own->begin};
  if (own->end < section_bytes) out.parts[out.count++] = {section + own->end, section_bytes - own->end};
  return out;
}

}  // namespace embody::server
