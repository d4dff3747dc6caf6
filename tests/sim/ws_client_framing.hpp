// RFC 6455 framing, client side, for embody-sim's users: the handshake's key and its accept check,
// masked frames out, server frames parsed in place. No I/O here (user_session.cpp does it).
//
// Why not Beast's websocket::stream: with it a user's reads and writes each go through Beast's
// state machine and buffers; framing by hand, one read takes every frame the socket holds and a
// pose goes out in one non-blocking send: 40% less simulator CPU per user-tick (issue 14).
// ws_client_framing_test.cpp checks this module against Beast both ways.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace embody::sim::ws {

// RFC 6455 5.2 opcodes.
enum Opcode : uint8_t {
  op_continuation = 0,
  op_text = 1,
  op_binary = 2,
  op_close = 8,
  op_ping = 9,
  op_pong = 10,
};
inline bool is_control(uint8_t opcode) { return (opcode & 0x8) != 0; }

inline constexpr size_t kMaxFrameHeader = 14;     // 2 + 8 (64-bit length) + 4 (masking key)
inline constexpr size_t kMaxControlPayload = 125;  // RFC 6455 5.5

// Sec-WebSocket-Key: 16 random bytes (OpenSSL's RAND_bytes), base64.
using HandshakeKey = std::array<char, 24>;
HandshakeKey make_handshake_key();
// Sec-WebSocket-Accept the server must answer `key` with: base64(SHA-1(key + RFC 6455 GUID)).
using HandshakeAccept = std::array<char, 28>;
HandshakeAccept accept_for(std::string_view key);
inline std::string_view view(const HandshakeKey& k) { return {k.data(), k.size()}; }
inline std::string_view view(const HandshakeAccept& a) { return {a.data(), a.size()}; }

// Writes the header of a final (FIN) frame of `payload_size` bytes into `out` (kMaxFrameHeader
// bytes at most) and returns its length. masked: the masking key is the header's last 4 bytes (a
// client must mask; unmasked frames are for tests of the server's refusal).
size_t write_frame_header(uint8_t* out, uint8_t opcode, size_t payload_size, uint32_t mask_key,
                          bool masked = true);
// XORs `n` bytes with the masking key as write_frame_header put it on the wire.
void mask_payload(uint8_t* p, size_t n, uint32_t mask_key);
// A whole masked frame: header, then `payload` masked. `out` holds kMaxFrameHeader +
// payload.size() bytes; returns the frame's length.
size_t encode_frame(uint8_t* out, uint8_t opcode, std::span<const uint8_t> payload, uint32_t mask_key);

// One frame from the server, seen in place in the read buffer.
struct Frame {
  uint8_t opcode = 0;
  bool fin = false;
  std::span<const uint8_t> payload;
};

enum class FrameFault : uint8_t {
  none,
  rsv_bits,  // RSV1-3 set: no extension was negotiated
  masked,    // a server must not mask (RFC 6455 5.1)
  too_large, // longer than the caller's limit
};

struct ParsedFrame {
  enum Status : uint8_t { incomplete, frame, bad } status = incomplete;
  size_t used = 0;       // frame: the bytes it takes (header and payload)
  size_t needed = 0;     // incomplete: the whole frame's size once the header is in, else 0
  FrameFault fault = FrameFault::none;
  uint64_t length = 0;   // the payload length the header says (too_large: for the message)
};

// Parses the frame at the start of `bytes`, accepting payloads up to `max_payload` bytes. Control
// frames' own rules (FIN, 125 bytes) are the caller's: it has to answer them anyway.
ParsedFrame parse_server_frame(std::span<const uint8_t> bytes, size_t max_payload, Frame& out);
// "frame with RSV bits set (no extension was negotiated)", ... (for the run's problem log).
std::string describe(const ParsedFrame& bad);

}  // namespace embody::sim::ws
