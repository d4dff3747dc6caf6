#include <embody/protocol/quat_pack.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

namespace embody::protocol {
namespace {

Quat random_unit(std::mt19937& rng) {
  std::normal_distribution<double> g;
  double c[4] = {g(rng), g(rng), g(rng), g(rng)};
  const double n = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);
  return {float(c[0] / n), float(c[1] / n), float(c[2] / n), float(c[3] / n)};
}

double norm(const Quat& q) {
  return std::sqrt(double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w);
}

TEST(QuatPack, IdentityLayout) {
  // w (index 3) is largest; x, y, z = 0 each quantise to round(511.5) = 512.
  EXPECT_EQ(pack_quat({0, 0, 0, 1}), (3u << 30) | (512u << 20) | (512u << 10) | 512u);
  // -identity is the same rotation and packs the same.
  EXPECT_EQ(pack_quat({0, 0, 0, -1}), pack_quat({0, 0, 0, 1}));
}

TEST(QuatPack, IndexBitsAndOrderOfTheOthers) {
  // y largest; the others in x, z, w order: x = 0 -> 512, z = 0 -> 512, w = -1/sqrt(2) -> 0,
  // after the sign flip that makes y positive.
  const float h = float(std::sqrt(0.5));
  const uint32_t w = pack_quat({0, -h * 1.0001f, 0, h});
  EXPECT_EQ(w >> 30, 1u);
  EXPECT_EQ((w >> 20) & 0x3ff, 512u);
  EXPECT_EQ((w >> 10) & 0x3ff, 512u);
  EXPECT_EQ(w & 0x3ff, 0u);
}

TEST(QuatPack, EndpointsOfTheRange) {
  // v = +1/sqrt(2) stores 1023, v = -1/sqrt(2) stores 0 (x and w tie; x, the lower index, is kept).
  const float h = float(std::sqrt(0.5));
  const uint32_t w = pack_quat({h, 0, 0, -h});
  EXPECT_EQ(w >> 30, 0u);
  EXPECT_EQ(w & 0x3ff, 0u);  // w = -h stays -h (x is already positive)
  const uint32_t v = pack_quat({-h, 0, 0, h});
  EXPECT_EQ(v >> 30, 0u);  // negated so x is positive: w becomes -h
  EXPECT_EQ(v & 0x3ff, 0u);
  const uint32_t u = pack_quat({0, 0, h, h});
  EXPECT_EQ(u >> 30, 2u);
  EXPECT_EQ(u & 0x3ff, 1023u);
}

TEST(QuatPack, DegenerateInputPacksAsIdentity) {
  const uint32_t id = pack_quat({0, 0, 0, 1});
  EXPECT_EQ(pack_quat({0, 0, 0, 0}), id);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(pack_quat({nan, 0, 0, 1}), id);
  EXPECT_EQ(pack_quat({0, inf, 0, 1}), id);
}

TEST(QuatPack, InputIsNormalisedFirst) {
  EXPECT_EQ(pack_quat({0, 0, 3, 0}), pack_quat({0, 0, 1, 0}));
  EXPECT_EQ(pack_quat({0.2f, 0.4f, 0.2f, 0.8f}), pack_quat({0.1f, 0.2f, 0.1f, 0.4f}));
}

TEST(QuatPack, UnpackAlwaysGivesAUnitQuaternion) {
  // Every index with every component at an extreme, including sums of squares above 1.
  for (uint32_t idx = 0; idx < 4; ++idx)
    for (uint32_t a : {0u, 1u, 511u, 512u, 1022u, 1023u})
      for (uint32_t b : {0u, 512u, 1023u})
        for (uint32_t c : {0u, 300u, 1023u}) {
          const Quat q = unpack_quat((idx << 30) | (a << 20) | (b << 10) | c);
          EXPECT_NEAR(norm(q), 1.0, 1e-6) << idx << " " << a << " " << b << " " << c;
          EXPECT_TRUE(std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) &&
                      std::isfinite(q.w));
        }
}

// The measured precision of the packing over many random rotations. Each stored component is off
// by at most half a step (sqrt(2)/1023/2 = 6.9e-4); the rebuilt largest one, d = sqrt(1 - a^2 -
// b^2 - c^2) with d >= 1/2 and each of a, b, c <= 1/sqrt(2), moves by up to sqrt(2) times each of
// those, so a component can be off by ~2e-3 and the rotation by ~2 |dq| ~ 4e-3 rad. The printed
// maximum goes in PROTOCOL.md.
TEST(QuatPack, MaxErrorOverRandomRotations) {
  std::mt19937 rng(5);
  double max_angle = 0, max_component = 0, sum_angle = 0;
  constexpr int kSamples = 200000;
  for (int i = 0; i < kSamples; ++i) {
    const Quat q = random_unit(rng);
    const Quat r = unpack_quat(pack_quat(q));
    const double angle = quat_angle(q, r);
    const double sign =
        (double(q.x) * r.x + double(q.y) * r.y + double(q.z) * r.z + double(q.w) * r.w) < 0 ? -1
                                                                                            : 1;
    max_component =
        std::max({max_component, std::fabs(q.x - sign * r.x), std::fabs(q.y - sign * r.y),
                  std::fabs(q.z - sign * r.z), std::fabs(q.w - sign * r.w)});
    max_angle = std::max(max_angle, angle);
    sum_angle += angle;
  }
  std::printf(
      "smallest-three 10-bit: max angle %.6f rad (%.4f deg), mean %.6f rad, max component %.6f\n",
      max_angle, max_angle * 180 / 3.14159265358979, sum_angle / kSamples, max_component);
  RecordProperty("max_angle_rad", std::to_string(max_angle));
  RecordProperty("max_component", std::to_string(max_component));
  EXPECT_LT(max_angle, 0.005);
  EXPECT_LT(max_component, 0.0025);
  EXPECT_GT(max_angle, 0.0005);  // a packing that stopped quantising would be a bug too
}

TEST(QuatPack, RepackingIsStable) {
  // unpack(pack(q)) packs to the same word, except when quantisation moved q across a tie
  // between two largest components; that changes the word, not the rotation.
  std::mt19937 rng(11);
  int changed = 0;
  for (int i = 0; i < 20000; ++i) {
    const uint32_t w = pack_quat(random_unit(rng));
    const uint32_t w2 = pack_quat(unpack_quat(w));
    if (w2 != w) {
      ++changed;
      EXPECT_LT(quat_angle(unpack_quat(w), unpack_quat(w2)), 0.005);
    }
  }
  EXPECT_LT(changed, 200);
}

TEST(QuatPack, QuatAngle) {
  EXPECT_NEAR(quat_angle({0, 0, 0, 1}, {0, 0, 0, -1}), 0.0, 1e-6);
  const float h = float(std::sqrt(0.5));
  EXPECT_NEAR(quat_angle({0, 0, 0, 1}, {h, 0, 0, h}), 3.14159265 / 2, 1e-5);
}

}  // namespace
}  // namespace embody::protocol
