// Every bound the protocol library enforces, in one place with defaults (the server maps its
// configuration onto these). PROTOCOL.md states the same defaults.
#pragma once

#include <cstddef>

namespace embody::protocol {

// Control messages (parse_client_message).
struct ParseLimits {
  size_t max_json_bytes = 8192;   // a text frame longer than this is json_too_large
  size_t max_json_depth = 8;      // objects/arrays nested deeper: json_too_deep (v1 needs 1)
  size_t max_name_bytes = 64;     // hello.name, UTF-8 bytes
  size_t max_room_bytes = 64;     // hello.room, join.room
  size_t max_avatar_bytes = 128;  // hello.avatar, set_avatar.avatar
  size_t max_token_bytes = 4096;  // hello.token (a JWT)
  double min_height = 0.5;        // hello.height, calibrate.height, metres
  double max_height = 2.5;
  double max_arm_span = 3.0;  // calibrate.arm_span, metres
  size_t max_features = 8;         // hello.features entries
  size_t max_feature_bytes = 32;   // each one, of [a-z0-9_]
};

// Pose frames (decode_pose).
struct PoseLimits {
  float max_radius = 50.0f;  // a tracked position farther from the room origin: pose_invalid
  float quat_norm_tolerance = 0.01f;  // | |q| - 1 | above this: pose_invalid
};

}  // namespace embody::protocol
