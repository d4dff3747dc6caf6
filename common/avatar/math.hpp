// Small math helpers on top of GLM shared by the loader, the classifier and the IK solver.
#pragma once

#include <cmath>
#include <cstddef>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace embody {

using vec3 = glm::vec3;
using quat = glm::quat;
using mat4 = glm::mat4;
#if defined(__SSE2__)
static_assert(offsetof(quat, x) == 0 && offsetof(quat, w) == 3 * sizeof(float) && sizeof(quat) == 4 * sizeof(float),
              "GLM quaternion layout is x, y, z, w (the SSE helpers below load it as one vector)");
#endif

// glTF stores quaternions as x, y, z, w; GLM's constructor takes w first. Build them by name.
inline quat quat_xyzw(float x, float y, float z, float w) { return quat(w, x, y, z); }

inline bool is_finite(float v) { return std::isfinite(v); }
inline bool is_finite(const vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
inline bool is_finite(const quat& q) {
#if defined(__SSE2__)
  // x - x is 0 for a finite x and NaN for an infinite or NaN one: four components in one test
  // (the solver checks every output rotation this way, each tick).
  const __m128 v = _mm_loadu_ps(&q.x);
  return _mm_movemask_ps(_mm_cmpeq_ps(_mm_sub_ps(v, v), _mm_setzero_ps())) == 0xF;
#else
  return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w);
#endif
}

// Local rest transform in glTF's order: local = T * R * S.
struct Transform {
  vec3 translation{0.0f};
  quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  vec3 scale{1.0f};

  mat4 matrix() const;
};

// Splits an affine matrix into T, R, S (shear is dropped; a negative determinant flips the X scale).
Transform decompose(const mat4& m);

inline vec3 transform_point(const mat4& m, const vec3& p) { return vec3(m * glm::vec4(p, 1.0f)); }
inline vec3 transform_dir(const mat4& m, const vec3& d) { return vec3(m * glm::vec4(d, 0.0f)); }

#if defined(__SSE2__)
// A lane permutation of v (_MM_SHUFFLE order). pshufd, not shufps: it writes a new register
// instead of overwriting its source, which saves a copy per shuffle; the bits only move.
template <int kImm>
inline __m128 permute_lanes(__m128 v) { return _mm_castsi128_ps(_mm_shuffle_epi32(_mm_castps_si128(v), kImm)); }
#endif

// q * v: GLM's rotation, v + 2 (w uv + uuv) with uv = cross(q.xyz, v) and uuv = cross(q.xyz, uv),
// lane-parallel on x86-64: each component goes through the same operations as in GLM's scalar
// code (the same result) in about half the instructions. The IK solver turns many vectors.
inline vec3 quat_rotate(const quat& q, const vec3& v) {
#if defined(__SSE2__)
  constexpr int yzx = _MM_SHUFFLE(3, 0, 2, 1), zxy = _MM_SHUFFLE(3, 1, 0, 2), www = _MM_SHUFFLE(3, 3, 3, 3);
  const __m128 Q = _mm_loadu_ps(&q.x), V = _mm_setr_ps(v.x, v.y, v.z, 0.0f);
  const __m128 q_yzx = permute_lanes<yzx>(Q), q_zxy = permute_lanes<zxy>(Q);
  // cross(a, b) = (a.y b.z - b.y a.z, a.z b.x - b.z a.x, a.x b.y - b.x a.y), as GLM writes it
  const __m128 uv = _mm_sub_ps(_mm_mul_ps(q_yzx, permute_lanes<zxy>(V)), _mm_mul_ps(permute_lanes<yzx>(V), q_zxy));
  const __m128 uuv = _mm_sub_ps(_mm_mul_ps(q_yzx, permute_lanes<zxy>(uv)), _mm_mul_ps(permute_lanes<yzx>(uv), q_zxy));
  const __m128 r = _mm_add_ps(V, _mm_mul_ps(_mm_add_ps(_mm_mul_ps(uv, permute_lanes<www>(Q)), uuv), _mm_set1_ps(2.0f)));
  alignas(16) float out[4];
  _mm_store_ps(out, r);
  return vec3(out[0], out[1], out[2]);
#else
  return q * v;
#endif
}

// a * b: GLM's Hamilton product, lane-parallel on x86-64 with each component's terms added in
// GLM's order (the same result) in under half the instructions.
inline quat quat_mul(const quat& a, const quat& b) {
#if defined(__SSE2__)
  // w = aw bw - ax bx - ay by - az bz     x = aw bx + ax bw + ay bz - az by
  // y = aw by + ay bw + az bx - ax bz     z = aw bz + az bw + ax by - ay bx
  const __m128 A = _mm_loadu_ps(&a.x), B = _mm_loadu_ps(&b.x);
  const __m128 minus_w = _mm_castsi128_ps(_mm_set_epi32(int(0x80000000), 0, 0, 0));
  const __m128 t1 = _mm_mul_ps(permute_lanes<_MM_SHUFFLE(3, 3, 3, 3)>(A), B);
  const __m128 t2 = _mm_mul_ps(permute_lanes<_MM_SHUFFLE(0, 2, 1, 0)>(A), permute_lanes<_MM_SHUFFLE(0, 3, 3, 3)>(B));
  const __m128 t3 = _mm_mul_ps(permute_lanes<_MM_SHUFFLE(1, 0, 2, 1)>(A), permute_lanes<_MM_SHUFFLE(1, 1, 0, 2)>(B));
  const __m128 t4 = _mm_mul_ps(permute_lanes<_MM_SHUFFLE(2, 1, 0, 2)>(A), permute_lanes<_MM_SHUFFLE(2, 0, 2, 1)>(B));
  const __m128 r = _mm_sub_ps(_mm_add_ps(_mm_add_ps(t1, _mm_xor_ps(t2, minus_w)), _mm_xor_ps(t3, minus_w)), t4);
  quat out;
  _mm_storeu_ps(&out.x, r);
  return out;
#else
  return a * b;
#endif
}

// glm::normalize(q), lane-parallel: |q|^2 summed as GLM does ((w² + x²) + (y² + z²)), the same
// identity for a zero quaternion, the same result.
inline quat quat_normalize(const quat& q) {
#if defined(__SSE2__)
  const __m128 Q = _mm_loadu_ps(&q.x), sq = _mm_mul_ps(Q, Q);
  const __m128 wx = _mm_add_ss(permute_lanes<_MM_SHUFFLE(3, 3, 3, 3)>(sq), sq);
  const __m128 yz = _mm_add_ss(permute_lanes<_MM_SHUFFLE(1, 1, 1, 1)>(sq), permute_lanes<_MM_SHUFFLE(2, 2, 2, 2)>(sq));
  const float len = _mm_cvtss_f32(_mm_sqrt_ss(_mm_add_ss(wx, yz)));
  if (len <= 0.0f) return quat(1, 0, 0, 0);
  quat out;
  _mm_storeu_ps(&out.x, _mm_mul_ps(Q, _mm_set1_ps(1.0f / len)));
  return out;
#else
  return glm::normalize(q);
#endif
}

// The shortest rotation that turns unit vector `from` onto unit vector `to`.
quat rotation_between(const vec3& from, const vec3& to);

}  // namespace embody
