// Smallest-three quaternion packing (32 bits), exactly as protocol/PROTOCOL.md (4.3) says:
// the largest-magnitude component is made positive and dropped; bits 31-30 hold its index
// (x=0, y=1, z=2, w=3); bits 29-20, 19-10, 9-0 hold the other three in x, y, z, w order, each
// stored as round((v + 1/sqrt(2)) / sqrt(2) * 1023).
#pragma once

#include <cstdint>

#include <embody/protocol/wire_types.hpp>

namespace embody::protocol {

// Normalises q first (a zero or non-finite q packs as identity). Cannot fail. The arithmetic is
// done in double so the browser codec (JS numbers are doubles) packs bit-identical words.
uint32_t pack_quat(const Quat& q);

// Always returns a unit quaternion (the dropped component is sqrt(max(0, 1 - a^2 - b^2 - c^2)),
// then the four are renormalised so rounding cannot leave it slightly off unit length).
Quat unpack_quat(uint32_t packed);

// Angle in radians between the rotations q and r (q and -q are the same rotation).
double quat_angle(const Quat& q, const Quat& r);

}  // namespace embody::protocol
