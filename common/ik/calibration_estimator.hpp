// A user's calibration from tracking alone, for a client that never says its height or arm span
// (no hello.height, no calibrate): what the first seconds of tracking tell.
//
// - Standing height: the highest headset seen during the first kHeightWindow seconds of head
//   tracking, over kEyeHeightRatio (a user joins standing; the web client asks for it). A height
//   outside kMinHeight..kMaxHeight (a seated user, a headset on a desk) is no estimate.
// - Arm span: the widest spread of the two controllers seen so far (the web client's join flow
//   asks for a T once) plus two hands (kHandLengthRatio of the height). A spread under
//   kMinSpreadShare of the height is no T: the arm span stays unknown and the arms keep their
//   length.
// Fixed size, no allocation: it lives in the room's per-user record and is fed every tick.
#pragma once

#include <embody/ik/solver.hpp>

namespace embody {

class CalibrationEstimator {
 public:
  static constexpr float kHeightWindow = 2.0f;      // seconds of head tracking
  static constexpr float kMinHeight = 1.2f, kMaxHeight = 2.2f;  // metres
  static constexpr float kMinSpreadShare = 0.65f;   // of the height (a T spreads the wrists ~0.78)

  // One tick's (validated) tracking, dt seconds since the last.
  void observe(const TrackingFrame& tracking, float dt);

  // The standing height once the window has passed and the highest headset gave a plausible one,
  // else 0.
  float height() const;
  // The arm span for a user of `height`, from the widest spread seen; 0 while no T was seen.
  float arm_span(float height) const;

  void reset() { *this = CalibrationEstimator{}; }

 private:
  float head_time_ = 0.0f;   // seconds of head tracking seen
  float highest_eye_ = 0.0f; // metres, within the window
  float widest_spread_ = 0.0f;
};

}  // namespace embody
