#include "ws_client_framing.hpp"

#include <openssl/evp.h>
#include <openssl/rand.h>
#include <openssl/sha.h>

#include <cstring>
#include <stdexcept>

namespace embody::sim::ws {
namespace {

constexpr std::string_view kAcceptGuid = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11";  // RFC 6455 1.3

// base64 of `n` bytes into `out` (4 * ceil(n / 3) characters, no terminator).
template <size_t N>
void base64(const unsigned char* in, size_t n, std::array<char, N>& out) {
  static_assert(N % 4 == 0);
  unsigned char text[N + 1];  // EVP_EncodeBlock writes a NUL after the text
  const int len = EVP_EncodeBlock(text, in, static_cast<int>(n));
  if (len != static_cast<int>(N)) throw std::logic_error("base64: unexpected length");
  std::memcpy(out.data(), text, N);
}

}  // namespace

HandshakeKey make_handshake_key() {
  unsigned char nonce[16];
  if (RAND_bytes(nonce, sizeof nonce) != 1) throw std::runtime_error("RAND_bytes failed");
  HandshakeKey key;
  base64(nonce, sizeof nonce, key);
  return key;
}

HandshakeAccept accept_for(std::string_view key) {
  std::string text(key);
  text += kAcceptGuid;
  unsigned char digest[SHA_DIGEST_LENGTH];
  SHA1(reinterpret_cast<const unsigned char*>(text.data()), text.size(), digest);
  HandshakeAccept accept;
  base64(digest, sizeof digest, accept);
  return accept;
}

size_t write_frame_header(uint8_t* h, uint8_t opcode, size_t size, uint32_t mask_key, bool masked) {
  const uint8_t mask_bit = masked ? 0x80 : 0x00;
  size_t n = 0;
  h[n++] = static_cast<uint8_t>(0x80 | opcode);
  if (size < 126) {
    h[n++] = static_cast<uint8_t>(mask_bit | size);
  } else if (size <= 0xffff) {
    h[n++] = mask_bit | 126;
    h[n++] = static_cast<uint8_t>(size >> 8);
    h[n++] = static_cast<uint8_t>(size);
  } else {
    h[n++] = mask_bit | 127;
    for (int i = 7; i >= 0; --i) h[n++] = static_cast<uint8_t>(static_cast<uint64_t>(size) >> (8 * i));
  }
  if (!masked) return n;
  std::memcpy(h + n, &mask_key, 4);
  return n + 4;
}

void mask_payload(uint8_t* p, size_t n, uint32_t mask_key) {
  uint8_t k[4];
  std::memcpy(k, &mask_key, 4);
  for (size_t i = 0; i < n; ++i) p[i] ^= k[i & 3];
}

size_t encode_frame(uint8_t* out, uint8_t opcode, std::span<const uint8_t> payload, uint32_t mask_key) {
  const size_t h = write_frame_header(out, opcode, payload.size(), mask_key);
  if (!payload.empty()) std::memcpy(out + h, payload.data(), payload.size());
  mask_payload(out + h, payload.size(), mask_key);
  return h + payload.size();
}

ParsedFrame parse_server_frame(std::span<const uint8_t> bytes, size_t max_payload, Frame& f) {
  ParsedFrame r;
  const uint8_t* p = bytes.data();
  const size_t n = bytes.size();
  if (n < 2) return r;
  r.status = ParsedFrame::bad;
  if (p[0] & 0x70) {
    r.fault = FrameFault::rsv_bits;
    return r;
  }
  if (p[1] & 0x80) {
    r.fault = FrameFault::masked;
    return r;
  }
  r.status = ParsedFrame::incomplete;
  uint64_t len = p[1] & 0x7f;
  size_t at = 2;
  if (len == 126) {
    if (n < 4) return r;
    len = static_cast<uint64_t>(p[2]) << 8 | p[3];
    at = 4;
  } else if (len == 127) {
    if (n < 10) return r;
    len = 0;
    for (size_t i = 0; i < 8; ++i) len = len << 8 | p[2 + i];
    at = 10;
  }
  r.length = len;
  if (len > max_payload) {
    r.status = ParsedFrame::bad;
    r.fault = FrameFault::too_large;
    return r;
  }
  if (n - at < len) {
    r.needed = at + static_cast<size_t>(len);
    return r;
  }
  f.opcode = p[0] & 0x0f;
  f.fin = (p[0] & 0x80) != 0;
  f.payload = {p + at, static_cast<size_t>(len)};
  r.status = ParsedFrame::frame;
  r.used = at + static_cast<size_t>(len);
  return r;
}

std::string describe(const ParsedFrame& bad) {
  switch (bad.fault) {
    case FrameFault::rsv_bits:
      return "frame with RSV bits set (no extension was negotiated)";
    case FrameFault::masked:
      return "masked frame from the server";
    case FrameFault::too_large:
      return "frame of " + std::to_string(bad.length) + " bytes";
    case FrameFault::none:
      break;
  }
  return "frame: no fault";
}

}  // namespace embody::sim::ws
