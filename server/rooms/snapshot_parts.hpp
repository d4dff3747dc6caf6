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

// The recipient's voice: how many records and packet bytes are not its own.
inline void others_voice(const SnapshotBuffer& b, uint32_t recipient, size_t& records, size_t& bytes,
                         const VoiceRun*& own) {
  records = bytes = 0;
  own = nullptr;
  for (const VoiceRun& run : b.runs()) {
    if (run.speaker == recipient) {
      own = &run;
      continue;
    }
    records += run.records;
    bytes += run.payload_bytes;
  }
}

inline SnapshotParts snapshot_parts(const SnapshotBuffer& b, uint32_t recipient, bool wants_voice) {
  SnapshotParts out;
  const uint8_t* p = b.data();
  const VoiceRun* own = nullptr;
  if (wants_voice) others_voice(b, recipient, out.voice_records, out.voice_bytes, own);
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
