// Checks raw tracking input before it reaches the solver: non-finite numbers, quaternions that
// are not unit length, and positions no human can produce are refused pose by pose.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include <embody/ik/solver.hpp>

namespace embody {

enum class TrackingReject : uint8_t { none, non_finite, unnormalised, too_far };
enum class TrackedPart : uint8_t { head, left, right };

std::string_view reject_name(TrackingReject r);
std::string_view part_name(TrackedPart p);

// Every bound in one place.
struct TrackingLimits {
  float quat_tolerance = 0.05f;        // | |q| - 1 | above this is refused; below, q is normalised
  float max_room_distance = 100.0f;    // metres from the room origin
  float max_head_height = 3.5f;        // metres above the floor
  float min_head_height = -0.5f;
  float max_hand_to_head = 2.5f;       // metres (an arm plus slack); ignored without a valid head
};

struct TrackingCheck {
  std::array<TrackingReject, 3> reason{};  // per part (head, left, right); none = accepted
  bool ok() const { return reason[0] == TrackingReject::none && reason[1] == TrackingReject::none &&
                           reason[2] == TrackingReject::none; }
  // The first rejected part, or nullopt-like: returns false when nothing was rejected.
  bool first_rejected(TrackedPart& part, TrackingReject& why) const;
};

// Validates `frame` in place: a rejected pose gets valid = false (the solver then holds it), an
// accepted rotation is normalised. Poses already marked invalid are left alone. Cannot fail.
TrackingCheck validate_tracking(TrackingFrame& frame, const TrackingLimits& limits = {});

}  // namespace embody
