// Voice: the "voice" extension (PROTOCOL.md 4.5). A client sends each Opus packet it encodes as a
// voice frame (kind 3); the server never decodes the audio, it relays the packets it received since
// the last tick as voice records behind that tick's snapshot entries (snapshot header flag
// kSnapshotVoiceFlag), to every member of the room but the speaker.
//
// Voice frame, client to server (little-endian):
//   u8 kind (3), u8 flags (reserved, 0), u16 seq, u32 capture_ms, then the Opus packet:
//   9..512 bytes in all, 1..504 bytes of audio.
// Voice record, in a snapshot after the last entry, repeated to the end of the frame:
//   u32 speaker id, u16 seq, u16 length, u32 capture_ms, then `length` bytes of audio.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <embody/protocol/byte_io.hpp>
#include <embody/protocol/protocol_error.hpp>

namespace embody::protocol {

inline constexpr size_t kVoiceHeaderSize = 8;
inline constexpr size_t kMaxVoiceFrameSize = 512;                                 // the whole frame
inline constexpr size_t kMaxVoicePayload = kMaxVoiceFrameSize - kVoiceHeaderSize;  // 504
inline constexpr size_t kVoiceRecordHeaderSize = 12;
inline constexpr uint8_t kVoiceFlagsKnown = 0;  // every flag bit is reserved in v1

namespace voice_frame_offset {
inline constexpr size_t kind = 0, flags = 1, seq = 2, capture_ms = 4, payload = 8;
}
namespace voice_record_offset {
inline constexpr size_t speaker = 0, seq = 4, length = 6, capture_ms = 8, payload = 12;
}

// A voice frame as a view: `payload` points into the frame it was decoded from.
struct VoiceFrame {
  uint8_t flags = 0;
  uint16_t seq = 0;         // the speaker's packet counter, wraps at 65536
  uint32_t capture_ms = 0;  // the speaker's clock at capture (ms, low 32 bits of the Unix time)
  std::span<const uint8_t> payload;
};

// A voice record decoded out of a snapshot (owns its bytes: for clients and tests).
struct VoiceRecord {
  uint32_t speaker = 0;
  uint16_t seq = 0;
  uint32_t capture_ms = 0;
  std::vector<uint8_t> data;
  friend bool operator==(const VoiceRecord&, const VoiceRecord&) = default;
};

constexpr size_t voice_frame_size(size_t payload) { return kVoiceHeaderSize + payload; }
constexpr size_t voice_record_size(size_t payload) { return kVoiceRecordHeaderSize + payload; }

// Writes the frame (its payload as given, not checked: a test may send a bad one on purpose).
std::vector<uint8_t> encode_voice(const VoiceFrame& frame);
// The same into `out`, exactly voice_frame_size(frame.payload.size()) bytes: no allocation.
void encode_voice(const VoiceFrame& frame, std::span<uint8_t> out);

// Validates a voice frame. Errors: bad_frame_kind (first byte != 3, checked first; a server has
// routed the frame by its kind already), voice_invalid ("voice: 8 bytes, expected 9..512", "voice:
// 600 bytes, the limit is 512", "voice.flags: reserved bits set"). Does not allocate.
Result<VoiceFrame> decode_voice(std::span<const uint8_t> frame);

// Writes one record at `p` (voice_record_size(frame.payload.size()) bytes): the relay's own encoder.
inline void put_voice_record(uint8_t* p, uint32_t speaker, const VoiceFrame& frame) {
  le::put_u32(p + voice_record_offset::speaker, speaker);
  le::put_u16(p + voice_record_offset::seq, frame.seq);
  le::put_u16(p + voice_record_offset::length, static_cast<uint16_t>(frame.payload.size()));
  le::put_u32(p + voice_record_offset::capture_ms, frame.capture_ms);
  std::copy(frame.payload.begin(), frame.payload.end(), p + voice_record_offset::payload);
}

}  // namespace embody::protocol
