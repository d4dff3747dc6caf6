#include <embody/ik/calibration_estimator.hpp>

#include <gtest/gtest.h>

namespace embody {
namespace {

TrackingFrame standing(float eye, float spread) {
  TrackingFrame f;
  f.head.valid = true;
  f.head.position = vec3(0.0f, eye, 0.0f);
  f.left.valid = f.right.valid = true;
  f.left.position = vec3(-0.5f * spread, 0.8f * eye, -0.2f);
  f.right.position = vec3(0.5f * spread, 0.8f * eye, -0.2f);
  return f;
}

void feed(CalibrationEstimator& e, const TrackingFrame& f, float seconds) {
  for (float t = 0.0f; t < seconds; t += 1.0f / 72.0f) e.observe(f, 1.0f / 72.0f);
}

TEST(CalibrationEstimator, StandingHeightFromTheHighestHeadsetOfTheFirstSeconds) {
  CalibrationEstimator e;
  feed(e, standing(1.55f, 0.4f), 1.0f);
  EXPECT_EQ(e.height(), 0.0f) << "no estimate before the window has passed";
  feed(e, standing(1.6f, 0.4f), 1.5f);
  EXPECT_NEAR(e.height(), 1.6f / kEyeHeightRatio, 1e-5f);
  // Later heights (a jump, a headset lifted off) change nothing.
  feed(e, standing(2.0f, 0.4f), 1.0f);
  EXPECT_NEAR(e.height(), 1.6f / kEyeHeightRatio, 1e-5f);
}

TEST(CalibrationEstimator, SeatedOrLostHeadGivesNoHeight) {
  CalibrationEstimator seated;
  feed(seated, standing(1.05f, 0.4f), 3.0f);  // 1.12 m: below kMinHeight
  EXPECT_EQ(seated.height(), 0.0f);
  CalibrationEstimator lost;
  TrackingFrame f = standing(1.6f, 0.4f);
  f.head.valid = false;
  feed(lost, f, 3.0f);
  EXPECT_EQ(lost.height(), 0.0f) << "no head tracking, no time in the window";
}

TEST(CalibrationEstimator, ArmSpanFromTheWidestSpreadOnceATWasHeld) {
  CalibrationEstimator e;
  const float height = 1.7f;
  feed(e, standing(1.6f, 0.6f), 1.0f);
  EXPECT_EQ(e.arm_span(height), 0.0f) << "hands held in front are no T";
  feed(e, standing(1.6f, 1.32f), 0.5f);
  EXPECT_NEAR(e.arm_span(height), 1.32f + 2.0f * kHandLengthRatio * height, 1e-5f);
  feed(e, standing(1.6f, 0.3f), 1.0f);
  EXPECT_NEAR(e.arm_span(height), 1.32f + 2.0f * kHandLengthRatio * height, 1e-5f) << "the widest spread stays";
  EXPECT_EQ(e.arm_span(0.0f), 0.0f);
}

}  // namespace
}  // namespace embody
