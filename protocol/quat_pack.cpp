#include <embody/protocol/quat_pack.hpp>

#include <algorithm>
#include <cmath>

namespace embody::protocol {
namespace {

// The same double literals the JS codec uses (Math.SQRT1_2, Math.SQRT2).
constexpr double kInvSqrt2 = 0.7071067811865476;
constexpr double kSqrt2 = 1.4142135623730951;
constexpr double kSteps = 1023.0;
// v -> (v + 1/sqrt(2)) / sqrt(2) * 1023 as one multiply, and back (the JS codec defines the same
// two constants the same way, so both round identically).
constexpr double kToSteps = kSteps / kSqrt2;
constexpr double kFromSteps = kSqrt2 / kSteps;

// round(x) for x in [0, 1023], ties up: what std::round and JS Math.round both give there.
// Spelled with a truncation because std::round is a library call without SSE4.1 and this runs
// 22 times per avatar per tick. x - t is exact (both below 2^11), so the tie test is exact too.
uint32_t quantise(double v) {
  const double x = std::clamp((v + kInvSqrt2) * kToSteps, 0.0, kSteps);
  const auto t = static_cast<uint32_t>(x);
  return t + (x - t >= 0.5 ? 1u : 0u);
}

double dequantise(uint32_t s) { return static_cast<double>(s) * kFromSteps - kInvSqrt2; }

}  // namespace

uint32_t pack_quat(const Quat& in) {
  double c[4] = {in.x, in.y, in.z, in.w};
  const double n = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);
  if (!std::isfinite(n) || n == 0.0) {
    c[0] = c[1] = c[2] = 0.0;
    c[3] = 1.0;
  } else {
    const double inv = 1.0 / n;
    for (double& v : c) v *= inv;
  }
  // Strict > keeps the lowest index on a tie, which the JS codec does the same way.
  int largest = 0;
  for (int i = 1; i < 4; ++i)
    if (std::fabs(c[i]) > std::fabs(c[largest])) largest = i;
  const double sign = c[largest] < 0 ? -1.0 : 1.0;
  uint32_t word = static_cast<uint32_t>(largest) << 30;
  int shift = 20;
  for (int i = 0; i < 4; ++i) {
    if (i == largest) continue;
    word |= quantise(sign * c[i]) << shift;
    shift -= 10;
  }
  return word;
}

Quat unpack_quat(uint32_t word) {
  const int largest = static_cast<int>(word >> 30);
  double c[4];
  double sum = 0.0;
  int shift = 20;
  for (int i = 0; i < 4; ++i) {
    if (i == largest) continue;
    c[i] = dequantise((word >> shift) & 0x3ff);
    sum += c[i] * c[i];
    shift -= 10;
  }
  c[largest] = std::sqrt(std::max(0.0, 1.0 - sum));
  // Three components at their extremes can sum past 1; renormalising keeps the result a rotation.
  const double inv = 1.0 / std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);
  return Quat{static_cast<float>(c[0] * inv), static_cast<float>(c[1] * inv),
              static_cast<float>(c[2] * inv), static_cast<float>(c[3] * inv)};
}

double quat_angle(const Quat& q, const Quat& r) {
  const double nq =
      std::sqrt(double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w);
  const double nr =
      std::sqrt(double(r.x) * r.x + double(r.y) * r.y + double(r.z) * r.z + double(r.w) * r.w);
  const double d =
      (double(q.x) * r.x + double(q.y) * r.y + double(q.z) * r.z + double(q.w) * r.w) / (nq * nr);
  return 2.0 * std::acos(std::min(1.0, std::fabs(d)));
}

}  // namespace embody::protocol
