#include <embody/protocol/voice_frame.hpp>

#include <string>

#include <embody/protocol/wire_types.hpp>

namespace embody::protocol {

namespace off = voice_frame_offset;

void encode_voice(const VoiceFrame& frame, std::span<uint8_t> out) {
  le::put_u8(out.data() + off::kind, static_cast<uint8_t>(FrameKind::voice));
  le::put_u8(out.data() + off::flags, frame.flags);
  le::put_u16(out.data() + off::seq, frame.seq);
  le::put_u32(out.data() + off::capture_ms, frame.capture_ms);
  std::copy(frame.payload.begin(), frame.payload.end(), out.begin() + off::payload);
}

std::vector<uint8_t> encode_voice(const VoiceFrame& frame) {
  std::vector<uint8_t> out(voice_frame_size(frame.payload.size()));
  encode_voice(frame, out);
  return out;
}

Result<VoiceFrame> decode_voice(std::span<const uint8_t> frame) {
  const size_t n = frame.size();
  if (n > 0 && frame[off::kind] != static_cast<uint8_t>(FrameKind::voice))
    return make_error(protocol_error::bad_frame_kind, "voice.kind: " + std::to_string(frame[0]) + ", expected 3");
  if (n > kMaxVoiceFrameSize)
    return make_error(protocol_error::voice_invalid,
                      "voice: " + std::to_string(n) + " bytes, the limit is " + std::to_string(kMaxVoiceFrameSize));
  if (n <= kVoiceHeaderSize)
    return make_error(protocol_error::voice_invalid, "voice: " + std::to_string(n) + " bytes, expected " +
                                                         std::to_string(kVoiceHeaderSize + 1) + ".." +
                                                         std::to_string(kMaxVoiceFrameSize));
  const uint8_t flags = frame[off::flags];
  if (flags & ~kVoiceFlagsKnown) return make_error(protocol_error::voice_invalid, "voice.flags: reserved bits set");
  VoiceFrame out;
  out.flags = flags;
  out.seq = le::get_u16(frame.data() + off::seq);
  out.capture_ms = le::get_u32(frame.data() + off::capture_ms);
  out.payload = frame.subspan(off::payload);
  return out;
}

}  // namespace embody::protocol
