// Small math helpers on top of GLM shared by the loader, the classifier and the IK solver.
#pragma once

#include <cmath>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace embody {

using vec3 = glm::vec3;
using quat = glm::quat;
using mat4 = glm::mat4;

// glTF stores quaternions as x, y, z, w; GLM's constructor takes w first. Build them by name.
inline quat quat_xyzw(float x, float y, float z, float w) { return quat(w, x, y, z); }

inline bool is_finite(float v) { return std::isfinite(v); }
inline bool is_finite(const vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
inline bool is_finite(const quat& q) {
  return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w);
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

// The shortest rotation that turns unit vector `from` onto unit vector `to`.
quat rotation_between(const vec3& from, const vec3& to);

}  // namespace embody
