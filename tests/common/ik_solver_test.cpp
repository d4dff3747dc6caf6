#include <embody/ik/solver.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <type_traits>

#include <embody/recognize/classifier.hpp>
#include <embody/eval/seed_classifier.hpp>
#include <embody/avatar/gltf_loader.hpp>
#include <embody/ik/apply_output.hpp>
#include <embody/eval/baseline_solver.hpp>
#include <embody/ik/rig.hpp>
#include "ik_test_rigs.hpp"
#include "test_paths.hpp"
#include <embody/ik/tracking_validation.hpp>
#include <embody/ik/two_bone.hpp>

// Counts heap allocations so that the tick path can be shown not to allocate.
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace embody {
namespace {

static_assert(std::is_trivially_copyable_v<IkState>, "IkState must be a fixed-size value (no heap)");

vec3 pos_of(const std::vector<mat4>& w, int node) { return vec3(w[node][3]); }
quat rot_of(const std::vector<mat4>& w, int node) { return decompose(w[node]).rotation; }
float quat_angle(const quat& a, const quat& b) { return 2.0f * std::acos(std::min(1.0f, std::abs(glm::dot(a, b)))); }

// A headset and controllers for a user standing at the origin facing -Z (yaw), hands at `l`/`r`.
TrackingFrame standing_frame(const IkRig& rig, float scale, float yaw, vec3 l, vec3 r) {
  TrackingFrame f;
  f.head.valid = true;
  f.head.rotation = glm::angleAxis(yaw, vec3(0, 1, 0));
  f.head.position = vec3(0, rig.eye_height() * scale, 0);
  f.left.valid = f.right.valid = true;
  f.left.position = l;
  f.right.position = r;
  // Palms facing each other, fingers forward.
  f.left.rotation = f.head.rotation * glm::angleAxis(-0.5f, vec3(0, 0, 1));
  f.right.rotation = f.head.rotation * glm::angleAxis(0.5f, vec3(0, 0, 1));
  return f;
}

struct Checker {
  const Skeleton& sk;
  const IkRig& rig;
  std::vector<mat4> world;

  // Every present slot's bone keeps its rest length (times the scale, and the arm's stretch, itself
  // within its bounds); returns the worst ratio error.
  float bone_error(const IkOutput& out) {
    apply_ik_output(sk, rig, out, world);
    float worst = 0.0f;
    for (float stretch : out.arm_stretch)
      if (!(stretch >= kArmStretchMin && stretch <= kArmStretchMax)) worst = std::max(worst, 1.0f);
    for (size_t s = 1; s < kBodySlotCount; ++s) {
      int ps = rig.parent_slot(slot_at(s));
      if (!rig.has(slot_at(s)) || ps < 0) continue;
      float rest = glm::length(rig.rest_position(slot_at(s)) - rig.rest_position(slot_at(ps))) * out.scale *
                   slot_length_factor(slot_at(s), out);
      if (rest < 1e-5f) continue;
      float now = glm::length(pos_of(world, rig.node(slot_at(s))) - pos_of(world, rig.node(slot_at(ps))));
      worst = std::max(worst, std::abs(now / rest - 1.0f));
    }
    return worst;
  }
};

void expect_unit_finite(const IkOutput& out) {
  for (const quat& q : out.local_rotation) {
    ASSERT_TRUE(is_finite(q));
    ASSERT_NEAR(glm::length(glm::vec4(q.x, q.y, q.z, q.w)), 1.0f, 1e-4f);
  }
  ASSERT_TRUE(is_finite(out.hips_translation));
  ASSERT_TRUE(is_finite(out.root_position));
  ASSERT_TRUE(is_finite(out.root_rotation));
  ASSERT_TRUE(std::isfinite(out.scale) && out.scale > 0.0f);
}

// Reach: random reachable hand targets land within 1 mm, hands take the controller's rotation,
// the head its headset pose; bones keep their lengths. Returns how many targets were checked.
int check_reach(const Skeleton& sk, const IkRig& rig, unsigned seed, int trials, const char* what) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Calibration cal;
  cal.height = 1.75f;
  IkState st;
  IkOutput out;
  Checker ck{sk, rig, {}};
  int checked = 0;
  for (int t = 0; t < trials; ++t) {
    float scale = cal.height * kEyeHeightRatio / rig.eye_height();
    float arm = (rig.upper_arm_length(0) + rig.forearm_length(0)) * scale;
    vec3 chest(0.0f, rig.eye_height() * scale * 0.8f, 0.0f);
    TrackingFrame f = standing_frame(rig, scale, 0.3f * u(rng), chest + arm * vec3(0.4f + 0.5f * u(rng), 0.5f * u(rng), -0.5f + 0.4f * u(rng)),
                                     chest + arm * vec3(-0.4f + 0.5f * u(rng), 0.5f * u(rng), -0.5f + 0.4f * u(rng)));
    f.left.rotation = glm::normalize(quat(u(rng), u(rng), u(rng), u(rng)) + quat(1.5f, 0, 0, 0));
    f.right.rotation = glm::normalize(quat(u(rng), u(rng), u(rng), u(rng)) + quat(1.5f, 0, 0, 0));
    solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
    expect_unit_finite(out);
    EXPECT_LT(ck.bone_error(out), 1e-4f) << what;
    const auto& w = ck.world;
    // Head: the headset a rigid tracker on the posed head would report is the one given.
    TrackedPose hs = headset_from_head(rig, pos_of(w, rig.node(Slot::head)), rot_of(w, rig.node(Slot::head)), out.scale);
    EXPECT_LT(glm::length(hs.position - f.head.position), 1e-3f) << what;
    EXPECT_LT(quat_angle(hs.rotation, f.head.rotation), 2e-3f) << what;
    for (int side = 0; side < 2; ++side) {
      const TrackedPose& target = side == 0 ? f.left : f.right;
      int hand = rig.node(side == 0 ? Slot::leftHand : Slot::rightHand);
      int ua = rig.node(side == 0 ? Slot::leftUpperArm : Slot::rightUpperArm);
      float reach = (rig.upper_arm_length(side) + rig.forearm_length(side)) * out.scale;
      float d = glm::length(target.position - pos_of(w, ua));
      TrackedPose c = controller_from_hand(rig, side, pos_of(w, hand), rot_of(w, hand));
      EXPECT_LT(quat_angle(c.rotation, target.rotation), 2e-3f) << what << " side " << side;
      if (d <= 0.98f * reach) {
        EXPECT_LT(glm::length(pos_of(w, hand) - target.position), 1e-3f) << what << " side " << side << " trial " << t;
        ++checked;
      }
    }
  }
  return checked;
}

TEST(TwoBoneIk, ReachesReachableTargetsAndSoftensFullExtension) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 10000; ++i) {
    float a = 0.2f + 0.2f * (u(rng) + 1.0f), b = 0.2f + 0.2f * (u(rng) + 1.0f);
    vec3 root(u(rng), u(rng), u(rng));
    vec3 dir = glm::normalize(vec3(u(rng), u(rng), u(rng)) + vec3(0, 0, 1e-3f));
    float d = (std::abs(a - b) + 0.01f) + (a + b) * 0.97f * (0.5f * (u(rng) + 1.0f)) * (1.0f - (std::abs(a - b) + 0.01f) / (a + b));
    vec3 target = root + dir * d;
    TwoBoneResult r = solve_two_bone(root, target, a, b, vec3(u(rng), u(rng), u(rng)), vec3(0, -1, 0), 0.02f);
    ASSERT_NEAR(glm::length(r.mid - root), a, 1e-4f);
    ASSERT_NEAR(glm::length(r.end - r.mid), b, 1e-4f);
    if (d < 0.98f * (a + b)) ASSERT_LT(glm::length(r.end - target), 1e-4f);
  }
  // Soft limit: continuous, monotonic, never past full length.
  float prev = 0.0f;
  for (float d = 0.0f; d < 2.0f; d += 0.001f) {
    float s = soft_reach(d, 1.0f, 0.02f);
    EXPECT_GE(s, prev - 1e-6f);
    EXPECT_LE(s, 1.0f);
    EXPECT_LT(s - prev, 0.0011f);
    prev = s;
  }
}

// One test per rig convention: all must reach, keep bones and face where the headset faces.
struct Convention {
  const char* name;
  test::RigOptions options;
};

class IkConvention : public ::testing::TestWithParam<Convention> {};

TEST_P(IkConvention, ReachesTargetsKeepsBonesStandsOnTheFloor) {
  test::TestRig r = test::make_test_rig(GetParam().options);
  IkRig rig(r.skeleton, r.map);
  ASSERT_TRUE(rig.valid()) << rig.error();
  EXPECT_GT(check_reach(r.skeleton, rig, 7, 200, GetParam().name), 100);

  // Standing still facing -Z: the feet are on the floor, the toes point where the head looks,
  // the hips sit under the head.
  Calibration cal;
  cal.height = 1.8f;
  IkState st;
  IkOutput out;
  float scale = cal.height * kEyeHeightRatio / rig.eye_height();
  TrackingFrame f = standing_frame(rig, scale, 0.0f, vec3(-0.25f, 1.0f, -0.3f), vec3(0.25f, 1.0f, -0.3f));
  for (int i = 0; i < 20; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  std::vector<mat4> w;
  apply_ik_output(r.skeleton, rig, out, w);
  vec3 head = pos_of(w, rig.node(Slot::head)), hips = pos_of(w, rig.node(Slot::hips));
  EXPECT_NEAR(head.x, hips.x, 0.05f);
  EXPECT_GT(head.y, hips.y + 0.3f);
  for (Slot foot : {Slot::leftFoot, Slot::rightFoot}) {
    vec3 p = pos_of(w, rig.node(foot));
    EXPECT_NEAR(p.y, (rig.rest_position(foot).y - rig.floor_height()) * scale, 0.01f) << GetParam().name;
  }
  // Anatomical left on the user's left (-X when facing -Z) whatever the names say.
  EXPECT_LT(pos_of(w, rig.node(Slot::leftUpperLeg)).x, pos_of(w, rig.node(Slot::rightUpperLeg)).x) << GetParam().name;
  EXPECT_LT(pos_of(w, rig.node(Slot::leftHand)).x, pos_of(w, rig.node(Slot::rightHand)).x) << GetParam().name;
  // With the hands in front of the chest, the elbows point down and back, not up or forward.
  f.left.position = vec3(-0.15f, 1.2f, -0.25f) * (scale * rig.eye_height() / 1.6f);
  f.right.position = vec3(0.15f, 1.2f, -0.25f) * (scale * rig.eye_height() / 1.6f);
  for (int i = 0; i < 20; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  apply_ik_output(r.skeleton, rig, out, w);
  for (int side = 0; side < 2; ++side) {
    vec3 u = pos_of(w, rig.node(side == 0 ? Slot::leftUpperArm : Slot::rightUpperArm));
    vec3 e = pos_of(w, rig.node(side == 0 ? Slot::leftLowerArm : Slot::rightLowerArm));
    vec3 h = pos_of(w, rig.node(side == 0 ? Slot::leftHand : Slot::rightHand));
    EXPECT_LT(glm::length(h - (side == 0 ? f.left.position : f.right.position)), 1e-3f) << GetParam().name;
    vec3 mid = 0.5f * (u + h);
    EXPECT_LT(e.y, mid.y) << GetParam().name << " elbow " << side;
    EXPECT_GT(e.z, mid.z) << GetParam().name << " elbow " << side;
  }
  // Knees bend forward when crouching.
  f.head.position.y -= 0.3f;
  for (int i = 0; i < 40; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  apply_ik_output(r.skeleton, rig, out, w);
  for (int side = 0; side < 2; ++side) {
    vec3 knee = pos_of(w, rig.node(side == 0 ? Slot::leftLowerLeg : Slot::rightLowerLeg));
    vec3 ankle = pos_of(w, rig.node(side == 0 ? Slot::leftFoot : Slot::rightFoot));
    EXPECT_LT(knee.z, ankle.z - 0.05f) << GetParam().name << " knee " << side;  // forward is -Z
  }
}

test::RigOptions opts(void (*f)(test::RigOptions&)) {
  test::RigOptions o;
  f(o);
  return o;
}

INSTANTIATE_TEST_SUITE_P(
    Rigs, IkConvention,
    ::testing::Values(Convention{"t_pose", {}}, Convention{"a_pose", opts([](test::RigOptions& o) { o.a_pose = true; })},
                      Convention{"bone_roll", opts([](test::RigOptions& o) { o.bone_roll = true; })},
                      Convention{"mirrored", opts([](test::RigOptions& o) { o.mirrored = true; o.bone_roll = true; })},
                      Convention{"z_up", opts([](test::RigOptions& o) { o.z_up = true; })},
                      Convention{"centimetres", opts([](test::RigOptions& o) { o.centimetres = true; o.a_pose = true; })},
                      Convention{"minimal", opts([](test::RigOptions& o) { o.no_shoulders = o.no_neck = o.no_toes = o.no_chest = true; })},
                      Convention{"small_rolled_zup_cm",
                                 opts([](test::RigOptions& o) { o.size = 0.6f; o.bone_roll = o.z_up = o.centimetres = true; o.seed = 9; })}),
    [](const ::testing::TestParamInfo<Convention>& i) { return std::string(i.param.name); });

// A million random inputs (a fifth of that in sanitizer builds, which run ~10x slower and whose
// memory and UB checks see every code path in the first inputs already): unit quaternions out,
// bone lengths kept, nothing non-finite.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr int kRandomInputs = 200000;
#else
constexpr int kRandomInputs = 1000000;
#endif
TEST(IkProperty, ManyRandomInputs) {
  std::vector<test::TestRig> rigs;
  rigs.push_back(test::make_test_rig({}));
  rigs.push_back(test::make_test_rig(opts([](test::RigOptions& o) { o.bone_roll = o.mirrored = true; o.seed = 4; })));
  rigs.push_back(test::make_test_rig(opts([](test::RigOptions& o) { o.z_up = o.centimetres = o.a_pose = true; o.no_neck = true; })));
  std::vector<IkRig> iks;
  for (auto& r : rigs) iks.emplace_back(r.skeleton, r.map);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  auto rq = [&] { return glm::normalize(quat(u(rng), u(rng), u(rng), u(rng)) + quat(1e-6f, 0, 0, 0)); };
  const int kInputs = kRandomInputs;
  int checked_bones = 0;
  float worst = 0.0f;
  for (size_t ri = 0; ri < iks.size(); ++ri) {
    const IkRig& rig = iks[ri];
    ASSERT_TRUE(rig.valid());
    Checker ck{rigs[ri].skeleton, rig, {}};
    IkState st;
    IkOutput out;
    Calibration cal;
    const int n = kInputs / static_cast<int>(iks.size()) + 1;
    for (int i = 0; i < n; ++i) {
      if (i % 5000 == 0) cal.height = 1.2f + 0.8f * (u(rng) + 1.0f) * 0.5f;  // recalibration now and then
      TrackingFrame f;
      f.head.valid = u(rng) > -0.9f;
      f.head.position = vec3(3.0f * u(rng), 1.1f + 1.0f * u(rng), 3.0f * u(rng));
      f.head.rotation = rq();
      TrackedPose* hands[2] = {&f.left, &f.right};
      for (TrackedPose* h : hands) {
        h->valid = u(rng) > -0.8f;
        float reach = u(rng) > 0.9f ? 3.0f : 0.9f;  // sometimes far out of reach
        h->position = f.head.position + reach * vec3(u(rng), u(rng), u(rng));
        h->rotation = rq();
      }
      float dt = u(rng) > 0.98f ? 0.5f : (1.0f / 72.0f) * (1.0f + 0.5f * u(rng));
      solve(rig, i % 7 == 0 ? Solver::baseline : Solver::full, cal, f, st, dt, out);
      for (const quat& q : out.local_rotation) {
        ASSERT_TRUE(is_finite(q)) << "input " << i;
        ASSERT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0f, 1e-4f) << "input " << i;
      }
      ASSERT_TRUE(is_finite(out.hips_translation) && is_finite(out.root_position) && is_finite(out.root_rotation));
      if (i % 64 == 0) {
        worst = std::max(worst, ck.bone_error(out));
        ++checked_bones;
      }
    }
  }
  EXPECT_GE(checked_bones, kRandomInputs / 64);  // every 64th input's bone lengths
  EXPECT_LT(worst, 1e-4f);
}

TEST(IkSolver, LostControllerHoldsThenRelaxes) {
  test::TestRig r = test::make_test_rig({});
  IkRig rig(r.skeleton, r.map);
  Calibration cal;
  IkState st;
  IkOutput out;
  std::vector<mat4> w;
  float scale = cal.height * kEyeHeightRatio / rig.eye_height();
  TrackingFrame f = standing_frame(rig, scale, 0.0f, vec3(-0.25f, 1.5f, -0.3f), vec3(0.25f, 1.3f, -0.3f));
  for (int i = 0; i < 10; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  apply_ik_output(r.skeleton, rig, out, w);
  vec3 held = pos_of(w, rig.node(Slot::leftHand));
  f.left.valid = false;
  for (int i = 0; i < 20; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);  // 0.28 s: holding
  apply_ik_output(r.skeleton, rig, out, w);
  EXPECT_LT(glm::length(pos_of(w, rig.node(Slot::leftHand)) - held), 0.01f);
  for (int i = 0; i < 200; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);  // 3 s: relaxed
  apply_ik_output(r.skeleton, rig, out, w);
  vec3 hand = pos_of(w, rig.node(Slot::leftHand)), shoulder = pos_of(w, rig.node(Slot::leftUpperArm));
  EXPECT_LT(hand.y, shoulder.y - 0.35f) << "a lost arm hangs down";
  EXPECT_GT(held.y, shoulder.y);  // it was raised before
  // The right hand still tracks.
  float reach = (rig.upper_arm_length(1) + rig.forearm_length(1)) * out.scale;
  ASSERT_LT(glm::length(f.right.position - pos_of(w, rig.node(Slot::rightUpperArm))), 0.98f * reach);
  EXPECT_LT(glm::length(pos_of(w, rig.node(Slot::rightHand)) - f.right.position), 1e-3f);
}

TEST(IkSolver, CalibrationScalesEyeHeightAndStaysStable) {
  test::TestRig r = test::make_test_rig(opts([](test::RigOptions& o) { o.centimetres = true; }));
  IkRig rig(r.skeleton, r.map);
  Calibration cal;
  cal.height = 1.6f;
  IkState st;
  IkOutput out;
  TrackingFrame f = standing_frame(rig, 1.0f, 0.0f, vec3(-0.3f, 1.0f, -0.3f), vec3(0.3f, 1.0f, -0.3f));
  solve(rig, Solver::full, cal, f, st, 0.0f, out);
  EXPECT_NEAR(out.scale * rig.eye_height(), 1.6f * kEyeHeightRatio, 1e-4f);
  float s0 = out.scale;
  f.head.position.y -= 0.5f;  // crouching does not rescale
  for (int i = 0; i < 50; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  EXPECT_EQ(out.scale, s0);
  cal.height = 1.9f;  // recalibration
  solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  EXPECT_NEAR(out.scale * rig.eye_height(), 1.9f * kEyeHeightRatio, 1e-4f);
}

TEST(IkSolver, BodyYawHasADeadZoneAndFollowsPastIt) {
  test::TestRig r = test::make_test_rig({});
  IkRig rig(r.skeleton, r.map);
  Calibration cal;
  IkState st;
  IkOutput out;
  float scale = cal.height * kEyeHeightRatio / rig.eye_height();
  TrackingFrame f = standing_frame(rig, scale, 0.0f, vec3(-0.2f, 1.0f, -0.3f), vec3(0.2f, 1.0f, -0.3f));
  f.left.valid = f.right.valid = false;
  for (int i = 0; i < 10; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  f.head.rotation = glm::angleAxis(0.25f, vec3(0, 1, 0));  // a glance: inside the dead zone
  solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  EXPECT_LT(std::abs(st.body_yaw), 0.05f);
  f.head.rotation = glm::angleAxis(1.2f, vec3(0, 1, 0));  // a real turn
  for (int i = 0; i < 144; ++i) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
  EXPECT_GT(st.body_yaw, 0.7f);
  EXPECT_LE(st.body_yaw, 1.2f + 1e-3f);
}

// Standing still but swaying (the head moves 10 cm side to side): no step. Walking (the head
// travels at 1.2 m/s and bobs twice per stride): the feet alternate, keep up with the body and
// never jump from one tick to the next.
TEST(IkSolver, SwayTakesNoStepAndWalkingAlternatesFeetWithoutJumps) {
  test::TestRig r = test::make_test_rig({});
  IkRig rig(r.skeleton, r.map);
  Calibration cal;
  const float scale = cal.height * kEyeHeightRatio / rig.eye_height();
  const float dt = 1.0f / 72.0f;
  std::vector<mat4> world;
  auto feet = [&](const IkOutput& out, vec3& l, vec3& rr) {
    apply_ik_output(r.skeleton, rig, out, world);
    l = pos_of(world, rig.node(Slot::leftFoot));
    rr = pos_of(world, rig.node(Slot::rightFoot));
  };
  {
    IkState st;
    IkOutput out;
    TrackingFrame f = standing_frame(rig, scale, 0.0f, vec3(-0.3f, 1.0f, -0.3f), vec3(0.3f, 1.0f, -0.3f));
    vec3 l0, r0, l, rr;
    bool stepped = false;
    for (int i = 0; i < 5 * 72; ++i) {
      f.head.position.x = 0.1f * std::sin(2.0f * i * dt);
      solve(rig, Solver::full, cal, f, st, dt, out);
      if (i == 0) feet(out, l0, r0);
      stepped = stepped || st.feet[0].step_t < 1.0f || st.feet[1].step_t < 1.0f;
    }
    feet(out, l, rr);
    EXPECT_FALSE(stepped) << "a sway is no step";
    EXPECT_LT(glm::length(l - l0), 0.01f);
    EXPECT_LT(glm::length(rr - r0), 0.01f);
  }
  IkState st;
  IkOutput out;
  TrackingFrame f = standing_frame(rig, scale, 0.0f, vec3(-0.3f, 1.0f, -0.3f), vec3(0.3f, 1.0f, -0.3f));
  f.left.valid = f.right.valid = false;
  const float eye = f.head.position.y, speed = 1.2f, bob_period = 0.55f;
  vec3 pl, pr;
  int lifts[2] = {0, 0}, alternations = 0, last = -1;
  bool was_up[2] = {false, false};
  float worst_speed = 0.0f, worst_lag = 0.0f;
  for (int i = 0; i < 6 * 72; ++i) {
    const float t = i * dt;
    f.head.position = vec3(0.0f, eye - 0.02f + 0.02f * std::cos(2.0f * 3.14159265f * t / bob_period), -speed * t);
    solve(rig, Solver::full, cal, f, st, dt, out);
    vec3 l, rr;
    feet(out, l, rr);
    if (i > 0) worst_speed = std::max(worst_speed, std::max(glm::length(l - pl), glm::length(rr - pr)) / dt);
    pl = l;
    pr = rr;
    for (int s = 0; s < 2; ++s) {
      const bool up = st.feet[s].step_t < 1.0f;
      if (up && !was_up[s]) {
        ++lifts[s];
        if (last >= 0 && last != s) ++alternations;
        last = s;
      }
      was_up[s] = up;
    }
    if (t > 2.0f) {
      const float body = f.head.position.z;
      worst_lag = std::max(worst_lag, std::max(std::abs(l.z - body), std::abs(rr.z - body)));
    }
  }
  const int steps = lifts[0] + lifts[1];
  EXPECT_GE(steps, 9) << "a 6 s walk at 1.2 m/s takes about a step per bob (11 bobs)";
  EXPECT_GE(alternations, steps - 3) << "the feet alternate";
  // A landing forced in one tick moved a foot ~0.9 m at once (60 m/s); a swing peaks near 8 m/s.
  EXPECT_LT(worst_speed, 12.0f * scale) << "no foot jumps";
  const float leg = (rig.thigh_length(0) + rig.shin_length(0)) * scale;
  EXPECT_LT(worst_lag, 0.9f * leg) << "the feet keep up with the body";
}

// A swinging foot clears the floor before it travels: while it is within 2 cm of the floor it
// drags (the foot skating a viewer sees), so the swing rises steeply. Walking at 1.2 m/s, the
// share of the swings' horizontal travel made that low stays small (6.9%; 10.5% with sin^2 lifts).
TEST(IkSolver, SwingingFootTravelsLittleNearTheFloor) {
  test::TestRig r = test::make_test_rig({});
  IkRig rig(r.skeleton, r.map);
  Calibration cal;
  const float scale = cal.height * kEyeHeightRatio / rig.eye_height();
  const float dt = 1.0f / 72.0f;
  IkState st;
  IkOutput out;
  TrackingFrame f = standing_frame(rig, scale, 0.0f, vec3(-0.3f, 1.0f, -0.3f), vec3(0.3f, 1.0f, -0.3f));
  f.left.valid = f.right.valid = false;
  const float eye = f.head.position.y, speed = 1.2f, bob_period = 0.55f;
  double low = 0.0, all = 0.0;
  vec3 before[2];
  for (int i = 0; i < 6 * 72; ++i) {
    const float t = i * dt;
    f.head.position = vec3(0.0f, eye - 0.02f + 0.02f * std::cos(2.0f * 3.14159265f * t / bob_period), -speed * t);
    for (int s = 0; s < 2; ++s) before[s] = st.feet[s].planted;
    solve(rig, Solver::full, cal, f, st, dt, out);
    if (i == 0) continue;
    for (int s = 0; s < 2; ++s) {
      const IkState::Foot& foot = st.feet[s];
      const vec3 d = foot.planted - before[s];
      const double moved = std::hypot(d.x, d.z);
      all += moved;
      if (foot.planted.y - rig.sides[s].ankle_height * scale < 0.02f) low += moved;
    }
  }
  ASSERT_GT(all, 3.0) << "the feet walked";
  std::printf("swing travel within 2 cm of the floor: %.1f%% of %.2f m\n", 100.0 * low / all, all);
  EXPECT_LT(low / all, 0.085);
}

TEST(IkSolver, SolveDoesNotAllocate) {
  test::TestRig r = test::make_test_rig({});
  IkRig rig(r.skeleton, r.map);
  Calibration cal;
  IkState st;
  IkOutput out;
  TrackingFrame f = standing_frame(rig, 1.0f, 0.0f, vec3(-0.3f, 1.2f, -0.3f), vec3(0.3f, 1.2f, -0.3f));
  const long before = g_allocations.load();
  for (int i = 0; i < 2000; ++i) {
    f.head.position.x = 0.002f * i;  // walking sideways: steps happen
    f.right.valid = (i / 100) % 2 == 0;  // a controller comes and goes
    solve(rig, i % 2 ? Solver::full : Solver::baseline, cal, f, st, 1.0f / 72.0f, out);
  }
  EXPECT_EQ(g_allocations.load(), before);
}

TEST(IkSolver, InvalidRigWritesIdentityWithoutCrashing) {
  Skeleton sk;
  HumanoidMap m;  // not a humanoid
  IkRig rig(sk, m);
  EXPECT_FALSE(rig.valid());
  EXPECT_FALSE(rig.error().empty());
  IkState st;
  IkOutput out;
  solve(rig, Solver::full, {}, {}, st, 0.01f, out);
  for (const quat& q : out.local_rotation) EXPECT_EQ(q, quat(1, 0, 0, 0));
}

TEST(TrackingValidation, RejectsBadPosesAndSaysWhy) {
  TrackingFrame f;
  f.head = {true, vec3(0, 1.6f, 0), quat(1, 0, 0, 0)};
  f.left = {true, vec3(NAN, 1, 0), quat(1, 0, 0, 0)};
  f.right = {true, vec3(0.3f, 1, 0), quat(2, 0, 0, 0)};
  TrackingCheck c = validate_tracking(f);
  EXPECT_FALSE(c.ok());
  EXPECT_EQ(c.reason[0], TrackingReject::none);
  EXPECT_EQ(c.reason[1], TrackingReject::non_finite);
  EXPECT_EQ(c.reason[2], TrackingReject::unnormalised);
  EXPECT_TRUE(f.head.valid);
  EXPECT_FALSE(f.left.valid);
  EXPECT_FALSE(f.right.valid);
  TrackedPart part;
  TrackingReject why;
  ASSERT_TRUE(c.first_rejected(part, why));
  EXPECT_EQ(part_name(part), "left");
  EXPECT_EQ(reject_name(why), "non_finite");

  TrackingFrame g;
  g.head = {true, vec3(0, 1.6f, 0), quat(1.01f, 0, 0, 0)};  // slightly off: accepted, normalised
  g.left = {true, vec3(0, 1.6f, 5.0f), quat(1, 0, 0, 0)};    // 5 m from the head
  g.right = {true, vec3(0, 1, 0), quat(INFINITY, 0, 0, 0)};
  c = validate_tracking(g);
  EXPECT_EQ(c.reason[0], TrackingReject::none);
  EXPECT_FLOAT_EQ(g.head.rotation.w, 1.0f);
  EXPECT_EQ(c.reason[1], TrackingReject::too_far);
  EXPECT_EQ(c.reason[2], TrackingReject::non_finite);
  TrackingFrame h;
  h.head = {true, vec3(1000, 1.6f, 0), quat(1, 0, 0, 0)};
  EXPECT_EQ(validate_tracking(h).reason[0], TrackingReject::too_far);
  TrackingFrame ok;
  ok.head = {true, vec3(0, 1.6f, 0), quat(1, 0, 0, 0)};
  EXPECT_TRUE(validate_tracking(ok).ok());
}

// The corpus avatars the classifier accepts and the project's default avatars: every one reaches.
void check_avatar_folder(const std::filesystem::path& dir) {
  int humanoids = 0;
  for (const auto& file : test::avatar_files(dir)) {
    Skeleton sk;
    try {
      sk = load_skeleton(file.string());
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    HumanoidMap map = classify(sk, Strategy::full);
    if (!map.humanoid) continue;
    ++humanoids;
    IkRig rig(sk, map);
    ASSERT_TRUE(rig.valid()) << file << ": " << rig.error();
    EXPECT_GT(check_reach(sk, rig, 11, 80, file.filename().string().c_str()), 10) << file;
  }
  EXPECT_GT(humanoids, 0) << dir;
}

TEST(IkCorpus, EveryCorpusHumanoidReachesAndKeepsBones) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  check_avatar_folder(*corpus / "avatars");
}

TEST(IkCorpus, DefaultAvatarsReachAndKeepBones) {
  auto dir = test::source_dir() / "assets" / "avatars";
  if (!std::filesystem::is_directory(dir) || test::avatar_files(dir).empty()) GTEST_SKIP() << "no default avatars in " << dir;
  check_avatar_folder(dir);
}

// An arm that ends at its forearm (no hand bone): the controller drives the forearm's tail, its end
// tip or, without one, the forearm taken 0.9 of the upper arm long; with fingers hanging from the
// forearm, their common start (the mean of their roots), not a fingertip; the pose stays finite
// and unit.
TEST(IkSolver, ArmWithoutHandReachesWithTheForearmsTail) {
  for (int kind : {0, 1, 2}) {
    const bool tip = kind == 0, fingers = kind == 2;
    SCOPED_TRACE(tip ? "forearm end tip" : fingers ? "fingers on the forearm" : "nothing after the forearm");
    test::RigOptions o;
    o.no_hands = true;
    o.no_hand_tip = !tip;
    o.fingers_on_forearm = fingers;
    test::TestRig tr = test::make_test_rig(o);
    IkRig rig(tr.skeleton, tr.map);
    ASSERT_TRUE(rig.valid()) << rig.error();
    // The fingers' roots: 0.563 along the arm, 0.01 in front on the mean, the elbow 0.01 behind.
    const float rest_forearm = tip ? 0.26f : fingers ? 0.284f : 0.9f * 0.28f;
    EXPECT_NEAR(rig.forearm_length(0), rest_forearm, 0.02f);
    Calibration cal;
    cal.height = 1.7f;
    IkState st;
    IkOutput out;
    std::vector<mat4> w;
    const float scale = cal.height * kEyeHeightRatio / rig.eye_height();
    const vec3 chest(0.0f, rig.eye_height() * scale * 0.8f, 0.0f);
    const float arm = (rig.upper_arm_length(0) + rig.forearm_length(0)) * scale;
    TrackingFrame f = standing_frame(rig, scale, 0.0f, chest + arm * vec3(0.45f, 0.1f, -0.3f), chest + arm * vec3(-0.4f, -0.2f, -0.25f));
    for (int t = 0; t < 30; ++t) solve(rig, Solver::full, cal, f, st, 1.0f / 72.0f, out);
    expect_unit_finite(out);
    apply_ik_output(tr.skeleton, rig, out, w);
    for (int side = 0; side < 2; ++side) {
      const vec3 target = side == 0 ? f.left.position : f.right.position;
      const vec3 shoulder = pos_of(w, rig.node(side == 0 ? Slot::leftUpperArm : Slot::rightUpperArm));
      ASSERT_LE(glm::length(target - shoulder), 0.98f * (rig.upper_arm_length(side) + rig.forearm_length(side)) * out.scale);
      EXPECT_LT(glm::length(wrist_position(rig, w, side) - target), 1e-3f) << "side " << side;
      if (tip) {  // the end tip is where the wrist is
        int end = -1;
        for (size_t i = 0; i < tr.skeleton.nodes.size(); ++i)
          if (tr.skeleton.nodes[i].name == (side == 0 ? "LeftForeArm_End" : "RightForeArm_End")) end = static_cast<int>(i);
        EXPECT_LT(glm::length(pos_of(w, end) - target), 1e-3f) << "side " << side;
      }
    }
  }
}

}  // namespace
}  // namespace embody
