// How the arms reach the controllers (issue 17): the calibrated arm span fits the avatar's arms to
// the user's, a controller beyond the arm's reach lengthens it (within kArmStretchMin..Max), the
// posed skeleton (apply_ik_output, as every client poses it) stretches the arm below the shoulder
// and nothing else, the chest turns toward a hand reaching ahead of the other, and elbows bent the
// wrong way are measured with the right sign.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include <embody/eval/joint_limits.hpp>
#include <embody/ik/apply_output.hpp>
#include <embody/ik/rig.hpp>
#include <embody/ik/solver.hpp>
#include "ik_test_rigs.hpp"

namespace embody {
namespace {

vec3 pos_of(const std::vector<mat4>& w, int node) { return vec3(w[node][3]); }

struct Bench {
  test::TestRig tr;
  IkRig rig;
  Calibration cal;
  float scale = 1.0f;

  explicit Bench(const test::RigOptions& o = {}) : tr(test::make_test_rig(o)), rig(tr.skeleton, tr.map) {
    cal.height = 1.75f;
    scale = cal.height * kEyeHeightRatio / rig.eye_height();
  }
  float arm(int side) const { return (rig.upper_arm_length(side) + rig.forearm_length(side)) * scale; }
  vec3 rest_shoulder(int side) const {
    // The rest shoulder joint in the room for a user at the origin facing -Z (the body frame).
    return (rig.rest_position(side_slot(Slot::leftUpperArm, side)) - vec3(0, rig.floor_height(), 0)) * scale;
  }
  // Headset at the rest eyes; each hand target `reach` arm lengths from its rest shoulder, straight
  // out to the side and a little forward.
  TrackingFrame frame(float reach_left, float reach_right) const {
    TrackingFrame f;
    f.head.valid = true;
    f.head.position = vec3(0, rig.eye_height() * scale, 0);
    for (int side = 0; side < 2; ++side) {
      TrackedPose& p = side == 0 ? f.left : f.right;
      const float reach = side == 0 ? reach_left : reach_right;
      p.valid = true;
      p.position = rest_shoulder(side) + reach * arm(side) * glm::normalize(vec3(side == 0 ? -1.0f : 1.0f, 0.0f, -0.3f));
      p.rotation = rig.hand_frame(side);
    }
    return f;
  }
  IkOutput solve_for(const TrackingFrame& f, int ticks = 40) {
    IkState st;
    IkOutput out;
    for (int t = 0; t < ticks; ++t) solve(rig, cal, f, st, 1.0f / 72.0f, out);
    return out;
  }
};

TEST(ArmStretch, ControllerBeyondTheArmIsReachedByLengtheningIt) {
  Bench b;
  ASSERT_TRUE(b.rig.valid()) << b.rig.error();
  const TrackingFrame f = b.frame(1.3f, 0.6f);
  const IkOutput out = b.solve_for(f);
  std::vector<mat4> w;
  apply_ik_output(b.tr.skeleton, b.rig, out, w);
  // The far hand: on its controller, the arm lengthened (the clavicle takes a little of the way).
  EXPECT_GT(out.arm_stretch[0], 1.1f);
  EXPECT_LE(out.arm_stretch[0], kArmStretchMax);
  EXPECT_LT(glm::length(wrist_position(b.rig, w, 0, out.arm_stretch[0]) - f.left.position), 1e-3f);
  // The near one: within reach, the arm keeps its length.
  EXPECT_EQ(out.arm_stretch[1], 1.0f);
  EXPECT_LT(glm::length(wrist_position(b.rig, w, 1) - f.right.position), 1e-3f);
}

TEST(ArmStretch, StretchStopsAtItsBound) {
  Bench b;
  const TrackingFrame f = b.frame(2.5f, 2.5f);
  const IkOutput out = b.solve_for(f);
  std::vector<mat4> w;
  apply_ik_output(b.tr.skeleton, b.rig, out, w);
  for (int side = 0; side < 2; ++side) {
    EXPECT_EQ(out.arm_stretch[side], kArmStretchMax);
    const vec3 target = side == 0 ? f.left.position : f.right.position;
    // Short of the target, but by the stretched arm pointing at it.
    EXPECT_GT(glm::length(wrist_position(b.rig, w, side, kArmStretchMax) - target), 0.2f * b.arm(side));
  }
}

TEST(ArmStretch, ArmSpanFitsTheArmsWithinTheBounds) {
  Bench b;
  const float shoulders = glm::length(b.rig.rest_position(Slot::leftUpperArm) - b.rig.rest_position(Slot::rightUpperArm)) * b.scale;
  // The arm span of a user whose arms (shoulder joint to wrist) are 1.1 times the scaled avatar's.
  auto span_for = [&](float fit) { return shoulders + 2.0f * fit * b.arm(0) + 2.0f * kHandLengthRatio * b.cal.height; };
  Calibration c = b.cal;
  c.arm_span = span_for(1.1f);
  const auto fit = arm_fit(b.rig, c, b.scale);
  EXPECT_NEAR(fit[0], 1.1f, 1e-4f);
  EXPECT_NEAR(fit[1], 1.1f, 1e-4f);
  c.arm_span = 0.0f;
  EXPECT_EQ(arm_fit(b.rig, c, b.scale)[0], 1.0f);
  c.arm_span = span_for(3.0f);
  EXPECT_EQ(arm_fit(b.rig, c, b.scale)[0], kArmStretchMax);
  c.arm_span = span_for(0.2f);
  EXPECT_EQ(arm_fit(b.rig, c, b.scale)[1], kArmStretchMin);
  // The solve uses it for a hand within reach.
  b.cal.arm_span = span_for(1.1f);
  const IkOutput out = b.solve_for(b.frame(0.6f, 0.6f));
  EXPECT_NEAR(out.arm_stretch[0], 1.1f, 1e-4f);
  EXPECT_NEAR(out.arm_stretch[1], 1.1f, 1e-4f);
}

TEST(ArmStretch, NewArmSpanRefitsWithoutAFreshState) {
  Bench b;
  IkState st;
  IkOutput out;
  const TrackingFrame f = b.frame(0.6f, 0.6f);
  for (int t = 0; t < 20; ++t) solve(b.rig, b.cal, f, st, 1.0f / 72.0f, out);
  const float time = st.time;
  Calibration c = b.cal;
  c.arm_span = 2.0f;
  solve(b.rig, c, f, st, 1.0f / 72.0f, out);
  EXPECT_GT(st.time, time);  // a reset would have restarted the clock
  EXPECT_EQ(st.hands[0].arm_fit, arm_fit(b.rig, c, st.scale)[0]);
  EXPECT_NE(st.hands[0].arm_fit, 1.0f);
}

// The rule every client follows (PROTOCOL.md, the hands extension): the children of the chain from
// the upper arm to the hand take the stretch; the shoulder, the hand's own children (fingers) and
// the other arm do not.
TEST(ArmStretch, PosedSkeletonStretchesOnlyTheArmBelowTheShoulder) {
  Bench b;
  IkOutput rest = b.solve_for(b.frame(0.6f, 0.6f));
  IkOutput stretched = rest;
  stretched.arm_stretch = {1.3f, 1.0f};
  std::vector<mat4> w0, w1;
  apply_ik_output(b.tr.skeleton, b.rig, rest, w0);
  apply_ik_output(b.tr.skeleton, b.rig, stretched, w1);
  auto dist = [](const std::vector<mat4>& w, int a, int c) { return glm::length(pos_of(w, a) - pos_of(w, c)); };
  const int ua = b.rig.node(Slot::leftUpperArm), la = b.rig.node(Slot::leftLowerArm), ha = b.rig.node(Slot::leftHand);
  const int finger = b.tr.map.nodes[index(Slot::leftIndex)];
  ASSERT_GE(finger, 0);
  EXPECT_NEAR(dist(w1, ua, la), 1.3f * dist(w0, ua, la), 1e-4f);
  EXPECT_NEAR(dist(w1, la, ha), 1.3f * dist(w0, la, ha), 1e-4f);
  EXPECT_NEAR(dist(w1, ha, finger), dist(w0, ha, finger), 1e-5f);
  EXPECT_LT(glm::length(pos_of(w1, ua) - pos_of(w0, ua)), 1e-5f);
  const int rha = b.rig.node(Slot::rightHand);
  EXPECT_LT(glm::length(pos_of(w1, rha) - pos_of(w0, rha)), 1e-5f);
  std::vector<float> factors;
  arm_stretch_factors(b.tr.skeleton, b.rig, stretched.arm_stretch, factors);
  EXPECT_EQ(factors[la], 1.3f);
  EXPECT_EQ(factors[ha], 1.3f);
  EXPECT_EQ(factors[finger], 1.0f);
  EXPECT_EQ(factors[ua], 1.0f);
}

TEST(ArmStretch, ArmWithoutHandStretchesItsForearmsTail) {
  test::RigOptions o;
  o.no_hands = true;
  Bench b(o);
  ASSERT_TRUE(b.rig.valid()) << b.rig.error();
  const TrackingFrame f = b.frame(1.25f, 1.25f);
  const IkOutput out = b.solve_for(f);
  std::vector<mat4> w;
  apply_ik_output(b.tr.skeleton, b.rig, out, w);
  for (int side = 0; side < 2; ++side) {
    EXPECT_GT(out.arm_stretch[side], 1.05f);
    const vec3 target = side == 0 ? f.left.position : f.right.position;
    EXPECT_LT(glm::length(wrist_position(b.rig, w, side, out.arm_stretch[side]) - target), 1e-3f) << "side " << side;
  }
}

// Beyond even the fully stretched arm: overhead, the clavicle shrugs further (a short-armed avatar
// reaching up); toward the floor with the head bowed, the torso leans less (a leaning torso lifts
// the shoulders toward the head). Either way the hand ends nearer than the arm alone would bring it.
TEST(ArmStretch, BeyondTheStretchedArmTheShoulderAndTorsoHelp) {
  Bench b;
  const float arm = b.arm(0);
  // Overhead: above the rest shoulder, 0.1 arm beyond what the fully stretched arm alone reaches.
  TrackingFrame up = b.frame(0.5f, 0.5f);
  up.left.position = b.rest_shoulder(0) + vec3(-0.05f, (kArmStretchMax + 0.1f) * arm, 0.0f);
  IkOutput out = b.solve_for(up);
  std::vector<mat4> w;
  apply_ik_output(b.tr.skeleton, b.rig, out, w);
  EXPECT_LT(glm::length(wrist_position(b.rig, w, 0, out.arm_stretch[0]) - up.left.position), 0.01f);
  // The floor: the head low and bowed (a deep stoop), both hands on the floor ahead of the feet,
  // beyond the fully stretched arms of the leaning torso (lean_keep stays 1 while they reach).
  TrackingFrame low = b.frame(0.5f, 0.5f);
  low.head.position = vec3(0.0f, 0.65f * b.rig.eye_height() * b.scale, -0.1f);
  low.head.rotation = glm::angleAxis(-1.1f, vec3(1, 0, 0));
  low.left.position = vec3(-0.15f, 0.02f, -0.35f);
  low.right.position = vec3(0.15f, 0.02f, -0.35f);
  IkState st;
  for (int t = 0; t < 60; ++t) solve(b.rig, b.cal, low, st, 1.0f / 72.0f, out);
  apply_ik_output(b.tr.skeleton, b.rig, out, w);
  EXPECT_LT(st.lean_keep, 1.0f) << "the torso straightened to reach the floor";
  for (int side = 0; side < 2; ++side) {
    const vec3 target = side == 0 ? low.left.position : low.right.position;
    EXPECT_LT(glm::length(wrist_position(b.rig, w, side, out.arm_stretch[side]) - target), 0.01f) << "side " << side;
  }
}

// A punch: the left hand far ahead of the right turns the chest against the hips so that the left
// shoulder comes forward; hands level leave it square; the same hands while walking leave it
// square too. (No clavicles: they would bring the far shoulder forward on their own.)
TEST(ChestTurn, TowardTheHandReachingAheadOfTheOther) {
  test::RigOptions o;
  o.no_shoulders = true;
  Bench b(o);
  ASSERT_TRUE(b.rig.valid()) << b.rig.error();
  // The chest's turn against the hips, radians about +Y (positive: the left shoulder forward).
  auto chest_turn = [&](float left_ahead, float walk_speed) {
    TrackingFrame f = b.frame(0.5f, 0.5f);
    f.left.position.z -= left_ahead;
    IkState st;
    IkOutput out;
    for (int t = 0; t < 40; ++t) {
      for (vec3* p : {&f.head.position, &f.left.position, &f.right.position}) p->z -= walk_speed / 72.0f;
      solve(b.rig, b.cal, f, st, 1.0f / 72.0f, out);
    }
    std::vector<mat4> w;
    apply_ik_output(b.tr.skeleton, b.rig, out, w);
    auto line_yaw = [&](Slot left, Slot right) {
      const vec3 d = pos_of(w, b.rig.node(right)) - pos_of(w, b.rig.node(left));
      return std::atan2(d.z, d.x);  // 0 when the right side is straight to the right (+X); + when it is behind
    };
    return line_yaw(Slot::leftUpperArm, Slot::rightUpperArm) - line_yaw(Slot::leftUpperLeg, Slot::rightUpperLeg);
  };
  // The body's heading follows the hands a little and the chest takes a share of the head's turn
  // against it, standing or walking: the hands' own turn is the difference between the two.
  EXPECT_NEAR(chest_turn(0.0f, 0.0f), 0.0f, 0.01f);
  EXPECT_GT(chest_turn(0.4f, 0.0f) - chest_turn(0.4f, 1.2f), 0.15f);
  EXPECT_LT(chest_turn(-0.4f, 0.0f) - chest_turn(-0.4f, 1.2f), -0.15f);
  std::printf("chest turn standing %.3f / %.3f, walking %.3f / %.3f\n", chest_turn(0.4f, 0.0f), chest_turn(-0.4f, 0.0f),
              chest_turn(0.4f, 1.2f), chest_turn(-0.4f, 1.2f));
}

// The elbow's bend is positive for the natural flexion and negative the wrong way: the forearm
// turned about the rest hinge (in the upper arm's frame) one way and the other.
TEST(JointLimits, ElbowBendHasTheSignOfTheFlexion) {
  Bench b;
  const IkOutput base = b.solve_for(b.frame(0.99f, 0.99f));  // arms nearly straight
  std::vector<mat4> w;
  apply_ik_output(b.tr.skeleton, b.rig, base, w);
  const float straight = elbow_bend_deg(b.tr.skeleton, b.rig, w, 0);
  EXPECT_LT(std::abs(straight), 25.0f);
  const size_t la = index(Slot::leftLowerArm);
  // The hinge in the forearm's parent's (the upper arm's) frame at rest.
  const vec3 hinge = glm::conjugate(b.rig.rest_rotation(Slot::leftUpperArm)) * b.rig.sides[0].elbow_hinge;
  for (float turn : {40.0f, -40.0f}) {
    IkOutput bent = base;
    bent.local_rotation[la] = glm::angleAxis(glm::radians(turn), hinge) * base.local_rotation[la];
    apply_ik_output(b.tr.skeleton, b.rig, bent, w);
    EXPECT_NEAR(elbow_bend_deg(b.tr.skeleton, b.rig, w, 0), straight + turn, 1.0f) << "turned " << turn;
  }
}

}  // namespace
}  // namespace embody
