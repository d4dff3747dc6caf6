// Internals shared by the IK solvers (full and baseline): the working pose in room space and
// its conversion to glTF local rotations. Not part of the public API.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <embody/ik/rig.hpp>
#include <embody/ik/solver.hpp>

namespace embody::ik {

inline constexpr float kPi = 3.14159265358979f;

// The pose being built: per slot the joint position (room, metres) and the world-space delta
// rotation D from the rest pose placed at yaw (so the posed world rotation is D * yaw * rest).
struct WorkPose {
  quat yaw{1, 0, 0, 0};   // placement yaw (room): about +Y only (yaw_quat), as yaw_rotate / qmul_yaw need
  float scale = 1.0f;
  std::array<vec3, kBodySlotCount> p{};
  std::array<quat, kBodySlotCount> d{};
  std::array<float, 2> arm_stretch{1.0f, 1.0f};  // per side, IkOutput::arm_stretch

  WorkPose() { d.fill(quat(1, 0, 0, 0)); }
};
// A fresh work pose to copy from (one block copy instead of filling per solve).
inline const WorkPose kFreshWorkPose{};

// 1 / sqrt(x) for x near 1 (renormalising unit quaternions): the hardware estimate and one
// Newton step (relative error ~1e-7), no division.
inline float rsqrt_near_one(float x) {
#if defined(__SSE2__)
  const float y = _mm_cvtss_f32(_mm_rsqrt_ss(_mm_set_ss(x)));
  return y * (1.5f - 0.5f * x * y * y);
#else
  return 1.0f / std::sqrt(x);
#endif
}

// l / |l| for a quaternion of length near 1, turned to w >= 0 (the output convention). The squares
// are summed in the order w, x, y, z on every path (the same rounding as the scalar code was).
inline quat unit_w_positive(const quat& l) {
#if defined(__SSE2__)
  const __m128 L = _mm_loadu_ps(&l.x), sq = _mm_mul_ps(L, L);
  __m128 sum = _mm_add_ss(permute_lanes<_MM_SHUFFLE(3, 3, 3, 3)>(sq), sq);
  sum = _mm_add_ss(sum, permute_lanes<_MM_SHUFFLE(1, 1, 1, 1)>(sq));
  sum = _mm_add_ss(sum, permute_lanes<_MM_SHUFFLE(2, 2, 2, 2)>(sq));
  float n = rsqrt_near_one(_mm_cvtss_f32(sum));
  if (l.w < 0.0f) n = -n;
  quat out;
  _mm_storeu_ps(&out.x, _mm_mul_ps(L, _mm_set1_ps(n)));
  return out;
#else
  float n = rsqrt_near_one(l.w * l.w + l.x * l.x + l.y * l.y + l.z * l.z);
  if (l.w < 0.0f) n = -n;
  return quat(l.w * n, l.x * n, l.y * n, l.z * n);
#endif
}

inline float wrap_angle(float a) {
  // Nearly every angle is already within a turn or two: no library call for those.
  if (a > kPi) a -= 2.0f * kPi;
  else if (a < -kPi) a += 2.0f * kPi;
  if (a >= -kPi && a <= kPi) return a;
  return std::remainder(a, 2.0f * kPi);
}
inline quat yaw_quat(float y) { return quat(std::cos(0.5f * y), 0.0f, std::sin(0.5f * y), 0.0f); }
// Heading of a viewer rotation (yaw about +Y; 0 looks toward -Z), robust looking straight down/up.
inline float view_yaw(const quat& q) {
  vec3 f = quat_rotate(q, vec3(0, 0, -1)), u = quat_rotate(q, vec3(0, 1, 0));
  vec3 v = f - u * f.y;
  if (v.x * v.x + v.z * v.z < 1e-12f) return 0.0f;
  return std::atan2(-v.x, -v.z);
}
inline quat conj(const quat& q) { return quat(q.w, -q.x, -q.y, -q.z); }
// Hamilton products a * b and conj(a) * b. SSE on x86-64 (GLM keeps quaternions as x, y, z, w;
// checked in avatar/math.hpp), plain floats elsewhere. write_output does two per slot.
#if defined(__SSE2__)
inline quat qmul(const quat& a, const quat& b) {
  const __m128 A = _mm_loadu_ps(&a.x), B = _mm_loadu_ps(&b.x);
  const __m128 s1 = _mm_castsi128_ps(_mm_set_epi32(int(0x80000000), 0, int(0x80000000), 0));          // + - + -
  const __m128 s2 = _mm_castsi128_ps(_mm_set_epi32(int(0x80000000), int(0x80000000), 0, 0));          // + + - -
  const __m128 s3 = _mm_castsi128_ps(_mm_set_epi32(int(0x80000000), 0, 0, int(0x80000000)));          // - + + -
  __m128 r = _mm_mul_ps(permute_lanes<_MM_SHUFFLE(3, 3, 3, 3)>(A), B);
  r = _mm_add_ps(r, _mm_xor_ps(_mm_mul_ps(permute_lanes<_MM_SHUFFLE(0, 0, 0, 0)>(A), permute_lanes<_MM_SHUFFLE(0, 1, 2, 3)>(B)), s1));
  r = _mm_add_ps(r, _mm_xor_ps(_mm_mul_ps(permute_lanes<_MM_SHUFFLE(1, 1, 1, 1)>(A), permute_lanes<_MM_SHUFFLE(1, 0, 3, 2)>(B)), s2));
  r = _mm_add_ps(r, _mm_xor_ps(_mm_mul_ps(permute_lanes<_MM_SHUFFLE(2, 2, 2, 2)>(A), permute_lanes<_MM_SHUFFLE(2, 3, 0, 1)>(B)), s3));
  quat out;
  _mm_storeu_ps(&out.x, r);
  return out;
}
#else
inline quat qmul(const quat& a, const quat& b) {
  return quat(a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
              a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w);
}
#endif
inline quat qmul_conj(const quat& a, const quat& b) { return qmul(quat(a.w, -a.x, -a.y, -a.z), b); }
// q * yaw for a yaw quaternion (x = z = 0, as yaw_quat makes it): every component of the product
// has only two non-zero terms, so this rounds exactly as qmul(q, yaw) does, at a fraction of the work.
inline quat qmul_yaw(const quat& q, const quat& yaw) {
#if defined(__SSE2__)
  // x, y, z, w = q * c + (q.z, q.w, q.x, q.y) * (-s, s, s, -s)
  const __m128 Q = _mm_loadu_ps(&q.x);
  const __m128 c = _mm_set1_ps(yaw.w), s = _mm_set_ps(-yaw.y, yaw.y, yaw.y, -yaw.y);
  const __m128 r = _mm_add_ps(_mm_mul_ps(Q, c), _mm_mul_ps(permute_lanes<_MM_SHUFFLE(1, 0, 3, 2)>(Q), s));
  quat out;
  _mm_storeu_ps(&out.x, r);
  return out;
#else
  const float c = yaw.w, s = yaw.y;
  return quat(q.w * c - q.y * s, q.x * c - q.z * s, q.y * c + q.w * s, q.z * c + q.x * s);
#endif
}
// yaw * q, the same way (two non-zero terms per component: the same rounding as the full product).
inline quat yaw_qmul(const quat& yaw, const quat& q) {
#if defined(__SSE2__)
  // x, y, z, w = q * c + (q.z, q.w, q.x, q.y) * (s, s, -s, -s)
  const __m128 Q = _mm_loadu_ps(&q.x);
  const __m128 c = _mm_set1_ps(yaw.w), s = _mm_set_ps(-yaw.y, -yaw.y, yaw.y, yaw.y);
  const __m128 r = _mm_add_ps(_mm_mul_ps(Q, c), _mm_mul_ps(permute_lanes<_MM_SHUFFLE(1, 0, 3, 2)>(Q), s));
  quat out;
  _mm_storeu_ps(&out.x, r);
  return out;
#else
  const float c = yaw.w, s = yaw.y;
  return quat(q.w * c - q.y * s, q.x * c + q.z * s, q.y * c + q.w * s, q.z * c - q.x * s);
#endif
}
// yaw * v for a yaw quaternion: GLM's rotation (v + 2 (w uv + uuv), uv = cross(q.xyz, v), uuv =
// cross(q.xyz, uv)) with the terms that are zero left out: the same operations on the same values,
// so the same result, for a quarter of the work. The solver turns many rest vectors by the yaw.
inline vec3 yaw_rotate(const quat& yaw, const vec3& v) {
  const float s = yaw.y, c = yaw.w;
  const float uv_x = s * v.z, uv_z = -(v.x * s);
  const float uuv_x = s * uv_z, uuv_z = -(uv_x * s);
  return vec3(v.x + (uv_x * c + uuv_x) * 2.0f, v.y, v.z + (uv_z * c + uuv_z) * 2.0f);
}
// Normalised linear blend of two rotations (shortest way): slerp's path without its trig; for
// blending weights, where constant angular speed does not matter.
inline quat nlerp(const quat& a, quat b, float t) {
  if (glm::dot(a, b) < 0.0f) b = quat(-b.w, -b.x, -b.y, -b.z);
  quat q(a.w + (b.w - a.w) * t, a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t);
  return quat_normalize(q);
}
// 1 - exp(-dt / tau) without exp: the same first-order filter gain, exact as dt -> 0.
inline float filter_gain(float dt, float tau) { return dt / (tau + dt); }
inline float smoothstep01(float t) {
  t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
  return t * t * (3.0f - 2.0f * t);
}
inline float smootherstep01(float t) {
  t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
  return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}

// Rest vector from a slot's parent slot to it, room space at the pose's yaw and scale.
inline vec3 rest_offset(const IkRig& rig, const WorkPose& w, size_t s) {
  int ps = rig.slots.parent[s];
  vec3 v = ps >= 0 ? rig.slots.rest_pos[s] - rig.slots.rest_pos[ps] : vec3(0.0f);
  return yaw_rotate(w.yaw, v * w.scale);
}
// Forward kinematics of one slot from its parent slot's position and delta.
inline void place(const IkRig& rig, WorkPose& w, size_t s) {
  int ps = rig.slots.parent[s];
  if (ps < 0) return;
  w.p[s] = w.p[ps] + quat_rotate(w.d[ps], rest_offset(rig, w, s));
}
// Delta inherited from the parent slot (a slot that is not posed moves rigidly with its parent).
inline void inherit(const IkRig& rig, WorkPose& w, size_t s) {
  int ps = rig.slots.parent[s];
  w.d[s] = ps >= 0 ? w.d[ps] : quat(1, 0, 0, 0);
}

// Writes the snapshot entry: root placement on the floor under the hips, the hips translation
// and every present slot's local rotation (rest rotation for absent ones is identity).
void write_output(const IkRig& rig, const WorkPose& w, IkOutput& out);
// The avatar standing in its rest pose at `position` (floor), facing `yaw`.
void write_rest(const IkRig& rig, float scale, const vec3& position, float yaw, IkOutput& out);

// Target for one hand this tick: the controller when valid, else held then relaxed to the side.
struct HandTarget {
  vec3 position{0.0f};
  quat rotation{1, 0, 0, 0};  // controller frame in room space
  bool tracked = false;
};
// `head_yaw` is the frame a held pose stays in, `body_yaw` the one the relaxed arm hangs in.
HandTarget hand_target(const IkRig& rig, int side, const TrackedPose& pose, const vec3& head_joint,
                       const quat& head_yaw, const quat& body_yaw, float scale, float dt, IkState::Hand& hs);

void solve_baseline(const IkRig& rig, const TrackingFrame& tracking, IkState& state, float dt, IkOutput& out);
void solve_full(const IkRig& rig, const TrackingFrame& tracking, IkState& state, float dt, IkOutput& out);

// What solve() does around a body solver (solve_full, or solve_baseline for the evaluation):
// clamps dt, calibrates the scale, stands at rest until the head is tracked, and never hands out
// a non-finite pose.
using BodySolver = void (*)(const IkRig&, const TrackingFrame&, IkState&, float, IkOutput&);
void solve_guarded(const IkRig& rig, BodySolver body_solver, const Calibration& calibration,
                   const TrackingFrame& tracking, IkState& state, float dt, IkOutput& out);

}  // namespace embody::ik
