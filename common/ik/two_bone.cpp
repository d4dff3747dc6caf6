#include <embody/ik/two_bone.hpp>

#include <algorithm>
#include <cmath>

namespace embody {

float soft_reach(float distance, float length, float soft) {
  const float start = (1.0f - soft) * length;
  if (distance <= start || soft <= 0.0f) return std::min(distance, length);
  const float band = soft * length;
  return length - band * std::exp(-(distance - start) / band);
}

vec3 any_perpendicular(const vec3& v) {
  vec3 c = std::abs(v.x) < 0.9f ? vec3(1, 0, 0) : vec3(0, 1, 0);
  return glm::normalize(glm::cross(v, c));
}

TwoBoneResult solve_two_bone(const vec3& root, const vec3& target, float a, float b, const vec3& pole,
                             const vec3& fallback_pole, float soft) {
  TwoBoneResult r;
  vec3 to = target - root;
  float d = glm::length(to);
  vec3 dir = d > 1e-7f ? to / d : vec3(0, -1, 0);
  auto perp_of = [&](const vec3& p) { return p - dir * glm::dot(p, dir); };
  vec3 perp = perp_of(pole);
  if (glm::dot(perp, perp) < 1e-10f) perp = perp_of(fallback_pole);
  if (glm::dot(perp, perp) < 1e-10f) perp = any_perpendicular(dir);
  perp = glm::normalize(perp);
  const float len = a + b;
  float ds = soft_reach(d, len, soft);
  ds = std::max(ds, std::abs(a - b) + 1e-5f * len);
  float cos_a = std::clamp((a * a + ds * ds - b * b) / (2.0f * a * ds), -1.0f, 1.0f);
  float sin_a = std::sqrt(std::max(0.0f, 1.0f - cos_a * cos_a));
  r.mid = root + a * (cos_a * dir + sin_a * perp);
  r.end = root + dir * ds;
  r.hinge = glm::normalize(glm::cross(perp, dir));
  r.reached = std::abs(ds - d) < 1e-4f * len;
  return r;
}

quat align_frames(const vec3& dir0, const vec3& hinge0, const vec3& dir1, const vec3& hinge1) {
  // The rotation between two orthonormal frames (dir, hinge, dir x hinge), the hinges made
  // perpendicular to their dirs first: one matrix product and one quaternion extraction (this
  // runs eight times per solve). Degenerate hinges: the shortest arc alone.
  vec3 h0 = hinge0 - dir0 * glm::dot(hinge0, dir0);
  vec3 h1 = hinge1 - dir1 * glm::dot(hinge1, dir1);
  const float l0 = glm::dot(h0, h0), l1 = glm::dot(h1, h1);
  if (l0 < 1e-12f || l1 < 1e-12f) return rotation_between(dir0, dir1);
  h0 *= 1.0f / std::sqrt(l0);
  h1 *= 1.0f / std::sqrt(l1);
  const glm::mat3 b0(dir0, h0, glm::cross(dir0, h0)), b1(dir1, h1, glm::cross(dir1, h1));
  return glm::quat_cast(b1 * glm::transpose(b0));  // unit: both frames are orthonormal
}

quat turn_about_hinge(const quat& upper, const vec3& dir0, const vec3& dir1, const vec3& hinge) {
  const vec3 v = quat_rotate(upper, dir0);
  const float c = std::clamp(glm::dot(v, dir1), -1.0f, 1.0f);
  const float sn = glm::dot(glm::cross(v, dir1), hinge);
  const float hw = std::sqrt(0.5f * (1.0f + c));
  float hs = std::sqrt(0.5f * (1.0f - c));
  if (sn < 0.0f) hs = -hs;
  const quat turn(hw, hinge.x * hs, hinge.y * hs, hinge.z * hs);
  return quat_mul(turn, upper);
}

quat twist_about(const quat& q, const vec3& axis) {
  float p = q.x * axis.x + q.y * axis.y + q.z * axis.z;
  quat t(q.w, axis.x * p, axis.y * p, axis.z * p);
  float n = std::sqrt(t.w * t.w + t.x * t.x + t.y * t.y + t.z * t.z);
  if (n < 1e-8f) return quat(1, 0, 0, 0);
  t = quat(t.w / n, t.x / n, t.y / n, t.z / n);
  if (t.w < 0.0f) t = quat(-t.w, -t.x, -t.y, -t.z);
  return t;
}

}  // namespace embody
