#include <embody/ik/calibration_estimator.hpp>

#include <algorithm>
#include <cmath>

namespace embody {

void CalibrationEstimator::observe(const TrackingFrame& tracking, float dt) {
  if (tracking.head.valid && std::isfinite(dt) && dt >= 0.0f) {
    if (head_time_ <= kHeightWindow) highest_eye_ = std::max(highest_eye_, tracking.head.position.y);
    head_time_ = std::min(head_time_ + dt, 1e6f);
  }
  if (tracking.left.valid && tracking.right.valid) {
    const float spread = glm::length(tracking.left.position - tracking.right.position);
    if (std::isfinite(spread)) widest_spread_ = std::max(widest_spread_, spread);
  }
}

float CalibrationEstimator::height() const {
  if (head_time_ < kHeightWindow) return 0.0f;
  const float h = highest_eye_ / kEyeHeightRatio;
  return h >= kMinHeight && h <= kMaxHeight ? h : 0.0f;
}

float CalibrationEstimator::arm_span(float height) const {
  if (!(height > 0.0f) || widest_spread_ < kMinSpreadShare * height) return 0.0f;
  return widest_spread_ + 2.0f * kHandLengthRatio * height;
}

}  // namespace embody
