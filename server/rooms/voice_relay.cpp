#include "rooms/voice_relay.hpp"

#include <algorithm>
#include <bit>

namespace embody::server {

namespace p = protocol;

size_t voice_section_capacity(std::span<User* const> users) {
  size_t waiting = 0;
  for (const User* u : users) waiting += u->voice.pending();
  if (waiting == 0) return 0;
  return std::bit_ceil(std::max<size_t>(4096, waiting * p::voice_record_size(p::kMaxVoicePayload)));
}

VoiceTotals append_voice_records(std::span<User* const> users, SnapshotBuffer* a, SnapshotBuffer* b) {
  VoiceTotals totals;
  if (!a && !b) return totals;
  const size_t room = std::min(a ? a->voice_room() : SIZE_MAX, b ? b->voice_room() : SIZE_MAX);
  uint8_t* out_a = a ? a->voice_section() : nullptr;
  uint8_t* out_b = b ? b->voice_section() : nullptr;
  size_t at = 0;
  for (User* u : users) {
    VoiceRun run;
    run.speaker = u->id;
    run.begin = static_cast<uint32_t>(at);
    u->voice.drain([&](const VoicePacket& packet) {
      const size_t size = p::voice_record_size(packet.length);
      if (room - at < size) return false;
      const p::VoiceFrame frame = packet.frame();
      if (out_a) p::put_voice_record(out_a + at, u->id, frame);
      if (out_b) p::put_voice_record(out_b + at, u->id, frame);
      at += size;
      ++run.records;
      run.payload_bytes += packet.length;
      return true;
    });
    if (run.records == 0) continue;
    run.end = static_cast<uint32_t>(at);
    if (a) a->add_run(run);
    if (b) b->add_run(run);
    totals.frames += run.records;
    ++totals.speakers;
  }
  if (a) a->finish_voice(at);
  if (b) b->finish_voice(at);
  return totals;
}

size_t discard_voice(std::span<User* const> users) {
  size_t n = 0;
  for (User* u : users) n += u->voice.drain([](const VoicePacket&) { return true; });
  return n;
}

}  // namespace embody::server
