// Little-endian loads and stores on raw bytes. memcpy keeps them free of alignment and aliasing
// traps; on a little-endian host (every target we ship) the byteswap branch compiles away.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>

namespace embody::protocol::le {

template <class U>
inline U to_le(U v) {
  static_assert(std::endian::native == std::endian::little ||
                std::endian::native == std::endian::big);
  if constexpr (std::endian::native == std::endian::big) {
    U r = 0;
    for (size_t i = 0; i < sizeof(U); ++i) r = static_cast<U>((r << 8) | ((v >> (8 * i)) & 0xff));
    return r;
  } else {
    return v;
  }
}

inline void put_u8(uint8_t* p, uint8_t v) { *p = v; }
inline void put_u16(uint8_t* p, uint16_t v) {
  v = to_le(v);
  std::memcpy(p, &v, 2);
}
inline void put_u32(uint8_t* p, uint32_t v) {
  v = to_le(v);
  std::memcpy(p, &v, 4);
}
inline void put_f32(uint8_t* p, float v) { put_u32(p, std::bit_cast<uint32_t>(v)); }

inline uint8_t get_u8(const uint8_t* p) { return *p; }
inline uint16_t get_u16(const uint8_t* p) {
  uint16_t v;
  std::memcpy(&v, p, 2);
  return to_le(v);
}
inline uint32_t get_u32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return to_le(v);
}
inline float get_f32(const uint8_t* p) { return std::bit_cast<float>(get_u32(p)); }

}  // namespace embody::protocol::le
