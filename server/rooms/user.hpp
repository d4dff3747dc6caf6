// A user in a room: what its session writes (latest pose, avatar choice, calibration requests)
// and what the room's tick keeps (IK state, last solved seq). Cross-thread fields are atomics or a
// LatestValue; the rest belongs to the room's strand.
//
// One User per room visit: a session makes a fresh one for every join, so a user is in at most
// one room's tick at a time (the room being left may still tick its old record for a moment).
// Exactly one session writes it and exactly one room reads it.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "avatars/avatar_registry.hpp"
#include <embody/ik/calibration_estimator.hpp>
#include <embody/ik/solver.hpp>
#include <embody/protocol/hands_block.hpp>
#include "rooms/latest_value.hpp"
#include "rooms/voice_queue.hpp"

namespace embody::server {

struct PoseInput {
  TrackingFrame frame;
  uint16_t seq = 0;
  uint8_t tracked_flags = 0;  // snapshot entry flags: which poses were valid
  // The frame's hands block (validated); flags 0 when it had none, so both hands are derived
  // from the buttons in an extended snapshot entry.
  protocol::HandsBlock hands;
};

struct User {
  uint32_t id = 0;
  std::string name;                          // fixed after hello
  bool wants_hands = false;                  // the session accepted "hands": fixed before the join
  bool wants_voice = false;                  // ... "voice": its snapshots carry the others' voice
  // Whether the client said its height (hello.height, calibrate) and its arm span (calibrate);
  // what it did not say the room measures from its tracking. Set before the join; afterwards a
  // calibrate request (requested_height) sets them on the room's strand.
  bool told_height = false, told_arm_span = false;

  // Written by the session, read by the tick.
  LatestValue<PoseInput> pose;
  VoiceQueue voice;                          // voice frames since the last tick (PROTOCOL.md 4.5)
  std::atomic<const Avatar*> avatar{nullptr};
  std::atomic<float> requested_height{0.0f}; // > 0: recalibrate to this height on the next tick
  std::atomic<float> requested_arm_span{0.0f};
  // Written by the tick, read by the session when it leaves: what the room measured of a user
  // that did not say it (0: nothing yet), carried into the session's next room.
  std::atomic<float> measured_height{0.0f}, measured_arm_span{0.0f};

  // The room strand's own.
  PoseInput last_input;
  bool has_input = false;
  const Avatar* solved_avatar = nullptr;
  Calibration calibration;
  CalibrationEstimator measured;             // for what the client did not say
  bool measured_height_taken = false;        // the measured height is adopted once
  IkState ik;
  IkOutput output;
};

}  // namespace embody::server
