// Full-body IK from a headset and two controllers. One IkRig per avatar (built once, read-only,
// shared by every user of that avatar); one IkState per user; solve() runs per user per tick and
// must not allocate.
#pragma once

#include <array>
#include <cstdint>

#include "humanoid.hpp"
#include "math.hpp"
#include "skeleton.hpp"

namespace embody {

struct TrackedPose {
  bool valid = false;
  vec3 position{0.0f};                       // metres, room space, Y up
  quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
};

// One client pose frame, already validated (finite, normalised, within reach of the room).
struct TrackingFrame {
  TrackedPose head, left, right;
  uint8_t left_grip = 0, left_trigger = 0, right_grip = 0, right_trigger = 0;
};

struct Calibration {
  float height = 1.7f;                       // the user's standing height, metres
  float arm_span = 0.0f;                     // 0: unknown
};

enum class Solver { full, baseline };

// What one solve produces: enough to fill a snapshot entry.
struct IkOutput {
  std::array<quat, kBodySlotCount> local_rotation;  // per body slot (identity for absent slots)
  vec3 hips_translation{0.0f};               // the hips node's local translation
  vec3 root_position{0.0f};                  // avatar placement in the room
  quat root_rotation{1.0f, 0.0f, 0.0f, 0.0f};
  float scale = 1.0f;                        // uniform avatar scale (calibration)
};

}  // namespace embody
