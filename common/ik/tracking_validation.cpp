#include <embody/ik/tracking_validation.hpp>

#include <cmath>

namespace embody {

std::string_view reject_name(TrackingReject r) {
  switch (r) {
    case TrackingReject::none: return "none";
    case TrackingReject::non_finite: return "non_finite";
    case TrackingReject::unnormalised: return "unnormalised";
    case TrackingReject::too_far: return "too_far";
  }
  return "unknown";
}

std::string_view part_name(TrackedPart p) {
  switch (p) {
    case TrackedPart::head: return "head";
    case TrackedPart::left: return "left";
    case TrackedPart::right: return "right";
  }
  return "unknown";
}

bool TrackingCheck::first_rejected(TrackedPart& part, TrackingReject& why) const {
  for (int i = 0; i < 3; ++i)
    if (reason[i] != TrackingReject::none) {
      part = static_cast<TrackedPart>(i);
      why = reason[i];
      return true;
    }
  return false;
}

namespace {

// Finite and unit-length checks shared by all three poses; normalises an accepted rotation.
TrackingReject check_pose(TrackedPose& p, const TrackingLimits& limits) {
  if (!is_finite(p.position) || !is_finite(p.rotation)) return TrackingReject::non_finite;
  float n = std::sqrt(p.rotation.x * p.rotation.x + p.rotation.y * p.rotation.y + p.rotation.z * p.rotation.z +
                      p.rotation.w * p.rotation.w);
  if (!(std::abs(n - 1.0f) <= limits.quat_tolerance)) return TrackingReject::unnormalised;
  if (!(glm::length(p.position) <= limits.max_room_distance)) return TrackingReject::too_far;
  p.rotation = quat(p.rotation.w / n, p.rotation.x / n, p.rotation.y / n, p.rotation.z / n);
  return TrackingReject::none;
}

}  // namespace

TrackingCheck validate_tracking(TrackingFrame& frame, const TrackingLimits& limits) {
  TrackingCheck c;
  TrackedPose* poses[3] = {&frame.head, &frame.left, &frame.right};
  for (int i = 0; i < 3; ++i) {
    if (!poses[i]->valid) continue;
    c.reason[i] = check_pose(*poses[i], limits);
  }
  if (frame.head.valid && c.reason[0] == TrackingReject::none &&
      !(frame.head.position.y <= limits.max_head_height && frame.head.position.y >= limits.min_head_height))
    c.reason[0] = TrackingReject::too_far;
  const bool head_ok = frame.head.valid && c.reason[0] == TrackingReject::none;
  for (int i = 1; i < 3; ++i)
    if (head_ok && poses[i]->valid && c.reason[i] == TrackingReject::none &&
        !(glm::length(poses[i]->position - frame.head.position) <= limits.max_hand_to_head))
      c.reason[i] = TrackingReject::too_far;
  for (int i = 0; i < 3; ++i)
    if (c.reason[i] != TrackingReject::none) poses[i]->valid = false;
  return c;
}

}  // namespace embody
