// Plain value types of the wire protocol. No GLM here on purpose: the protocol library stays
// free of the math stack; the server converts at its edge (glm::quat takes w first, these x first).
#pragma once

#include <cstddef>
#include <cstdint>

namespace embody::protocol {

inline constexpr int kProtocolVersion = 1;

// First byte of every binary frame.
enum class FrameKind : uint8_t { pose = 1, snapshot = 2, voice = 3 };

struct Vec3 {
  float x = 0, y = 0, z = 0;
  friend bool operator==(const Vec3&, const Vec3&) = default;
};

// glTF component order (x, y, z, w).
struct Quat {
  float x = 0, y = 0, z = 0, w = 1;
  friend bool operator==(const Quat&, const Quat&) = default;
};

// Grip and trigger of both controllers, 0 (released) .. 255 (fully pressed).
struct Buttons {
  uint8_t left_grip = 0, left_trigger = 0, right_grip = 0, right_trigger = 0;
  friend bool operator==(const Buttons&, const Buttons&) = default;
};

}  // namespace embody::protocol
