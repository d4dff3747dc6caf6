#include <embody/avatar/math.hpp>

#include <glm/gtc/matrix_transform.hpp>

namespace embody {

mat4 Transform::matrix() const {
  mat4 m = glm::mat4_cast(rotation);
  m[0] *= scale.x;
  m[1] *= scale.y;
  m[2] *= scale.z;
  m[3] = glm::vec4(translation, 1.0f);
  return m;
}

Transform decompose(const mat4& m) {
  Transform t;
  t.translation = vec3(m[3]);
  vec3 c0(m[0]), c1(m[1]), c2(m[2]);
  t.scale = vec3(glm::length(c0), glm::length(c1), glm::length(c2));
  if (glm::dot(glm::cross(c0, c1), c2) < 0.0f) t.scale.x = -t.scale.x;
  glm::mat3 r(t.scale.x != 0.0f ? c0 / t.scale.x : vec3(1, 0, 0),
              t.scale.y != 0.0f ? c1 / t.scale.y : vec3(0, 1, 0),
              t.scale.z != 0.0f ? c2 / t.scale.z : vec3(0, 0, 1));
  t.rotation = glm::normalize(glm::quat_cast(r));
  return t;
}

quat rotation_between(const vec3& from, const vec3& to) {
  float d = glm::dot(from, to);
  if (d >= 1.0f - 1e-7f) return quat(1, 0, 0, 0);
  if (d <= -1.0f + 1e-7f) {
    // Opposite vectors: any axis perpendicular to `from` will do.
    vec3 axis = glm::cross(vec3(1, 0, 0), from);
    if (glm::dot(axis, axis) < 1e-8f) axis = glm::cross(vec3(0, 1, 0), from);
    return glm::angleAxis(glm::pi<float>(), glm::normalize(axis));
  }
  vec3 c = glm::cross(from, to);
  quat q(1.0f + d, c.x, c.y, c.z);
  return glm::normalize(q);
}

}  // namespace embody
