#include <embody/recognize/body_geometry.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <utility>

namespace embody {
namespace {

float degrees_between(const vec3& a, const vec3& b) {
  float la = glm::length(a), lb = glm::length(b);
  if (la < 1e-12f || lb < 1e-12f) return 180.0f;
  float c = std::clamp(glm::dot(a, b) / (la * lb), -1.0f, 1.0f);
  return glm::degrees(std::acos(c));
}

vec3 normalized_or(const vec3& v, const vec3& fallback) {
  float l = glm::length(v);
  return l > 1e-12f ? v / l : fallback;
}

void swap_slots(HumanoidMap& m, Slot a) {
  std::swap(m.nodes[index(a)], m.nodes[index(mirror(a))]);
}

}  // namespace

vec3 snap_to_axis(const vec3& v, float max_degrees) {
  float l = glm::length(v);
  if (l < 1e-12f) return {0, 1, 0};
  vec3 n = v / l;
  int axis = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(n[i]) > std::abs(n[axis])) axis = i;
  vec3 a(0.0f);
  a[axis] = n[axis] > 0 ? 1.0f : -1.0f;
  return degrees_between(n, a) <= max_degrees ? a : n;
}

vec3 flatten(const vec3& v, const vec3& up) { return v - up * glm::dot(v, up); }

BodyFrame body_frame(const RigGraph& g, const HumanoidMap& m) {
  BodyFrame f;
  const int hips = m.node(Slot::hips), head = m.node(Slot::head);
  if (hips >= 0 && head >= 0) f.up = snap_to_axis(g.pos(head) - g.pos(hips), 30.0f);

  // 1. Toes: the foot's farthest point beyond the ankle, projected on the ground plane.
  vec3 toes(0.0f);
  for (Slot foot_slot : {Slot::leftFoot, Slot::rightFoot}) {
    int foot = m.node(foot_slot);
    if (foot < 0) continue;
    int tip = m.node(foot_slot == Slot::leftFoot ? Slot::leftToes : Slot::rightToes);
    if (tip < 0) {
      float best = 0.0f;
      for (int d : g.sk.descendants(foot))
        if (g.member[d] && g.dist(foot, d) > best) best = g.dist(foot, d), tip = d;
    }
    if (tip >= 0) toes += flatten(g.pos(tip) - g.pos(foot), f.up);
  }
  vec3 fwd(0.0f);
  if (glm::length(toes) > 0.01f * g.scale) {
    fwd = toes;
    f.facing_from = "toes";
  }

  // 2. The face: eyes, jaw, nose in front of the head.
  if (f.facing_from.empty() && head >= 0) {
    vec3 sum(0.0f);
    int n = 0;
    for (int d : g.sk.descendants(head))
      if (g.names[d].role == BoneRole::face) sum += g.pos(d), ++n;
    if (n > 0) {
      vec3 v = flatten(sum / float(n) - g.pos(head), f.up);
      if (glm::length(v) > 0.005f * g.scale) {
        fwd = v;
        f.facing_from = "face";
      }
    }
  }

  // 3. The knees bend forward: the knee in front of the hip-ankle line.
  if (f.facing_from.empty()) {
    vec3 sum(0.0f);
    for (auto [t, c, ft] : {std::tuple{Slot::leftUpperLeg, Slot::leftLowerLeg, Slot::leftFoot},
                            std::tuple{Slot::rightUpperLeg, Slot::rightLowerLeg, Slot::rightFoot}}) {
      if (m.node(t) < 0 || m.node(c) < 0 || m.node(ft) < 0) continue;
      vec3 mid = 0.5f * (g.pos(m.node(t)) + g.pos(m.node(ft)));
      sum += flatten(g.pos(m.node(c)) - mid, f.up);
    }
    if (glm::length(sum) > 0.004f * g.scale) {
      fwd = sum;
      f.facing_from = "knees";
    }
  }

  f.facing_found = !f.facing_from.empty();
  if (!f.facing_found) {
    f.facing_from = "default";
    fwd = flatten(vec3(0, 0, 1), f.up);
    if (glm::length(fwd) < 1e-3f) fwd = flatten(vec3(0, -1, 0), f.up);
  }
  f.forward = normalized_or(flatten(snap_to_axis(fwd, 25.0f), f.up), vec3(0, 0, 1));
  f.left = normalized_or(glm::cross(f.up, f.forward), vec3(1, 0, 0));
  return f;
}

bool put_on_anatomical_side(const RigGraph& g, const BodyFrame& f, HumanoidMap& m, bool arms) {
  using Probes = std::array<std::pair<Slot, Slot>, 3>;
  const Probes arm_probes{{{Slot::leftUpperArm, Slot::rightUpperArm},
                           {Slot::leftShoulder, Slot::rightShoulder},
                           {Slot::leftHand, Slot::rightHand}}};
  const Probes leg_probes{{{Slot::leftUpperLeg, Slot::rightUpperLeg},
                           {Slot::leftLowerLeg, Slot::rightLowerLeg},
                           {Slot::leftFoot, Slot::rightFoot}}};
  const Probes& probes = arms ? arm_probes : leg_probes;
  float side = 0.0f;
  for (auto [l, r] : probes) {
    if (m.node(l) < 0 || m.node(r) < 0) continue;
    side = glm::dot(g.pos(m.node(l)) - g.pos(m.node(r)), f.left);
    if (std::abs(side) > 1e-3f * g.scale) break;
  }
  if (side >= 0.0f) return false;
  if (arms) {
    for (Slot s : {Slot::leftShoulder, Slot::leftUpperArm, Slot::leftLowerArm, Slot::leftHand, Slot::leftThumb,
                   Slot::leftIndex, Slot::leftMiddle, Slot::leftRing, Slot::leftLittle})
      swap_slots(m, s);
  } else {
    for (Slot s : {Slot::leftUpperLeg, Slot::leftLowerLeg, Slot::leftFoot, Slot::leftToes}) swap_slots(m, s);
  }
  return true;
}

std::string rest_pose(const RigGraph& g, const BodyFrame& f, const HumanoidMap& m) {
  bool t = true, a = true;
  for (auto [u, l, h] : {std::tuple{Slot::leftUpperArm, Slot::leftLowerArm, Slot::leftHand},
                         std::tuple{Slot::rightUpperArm, Slot::rightLowerArm, Slot::rightHand}}) {
    if (m.node(u) < 0 || m.node(l) < 0) return "other";
    vec3 upper = g.pos(m.node(l)) - g.pos(m.node(u));
    // Without a hand bone the forearm ends at its end tip; with none, the upper arm says the pose.
    int wrist = m.node(h) >= 0 ? m.node(h) : g.main_chain(m.node(l)).back();
    vec3 lower = wrist != m.node(l) ? g.pos(wrist) - g.pos(m.node(l)) : upper;
    float elevation = 90.0f - degrees_between(upper, f.up);
    bool straight = degrees_between(upper, lower) < 30.0f;
    t = t && straight && elevation > -20.0f && elevation < 25.0f;
    a = a && straight && elevation <= -20.0f && elevation > -65.0f;
  }
  for (auto [u, ft] : {std::pair{Slot::leftUpperLeg, Slot::leftFoot}, std::pair{Slot::rightUpperLeg, Slot::rightFoot}}) {
    if (m.node(u) < 0 || m.node(ft) < 0) return "other";
    if (degrees_between(g.pos(m.node(ft)) - g.pos(m.node(u)), -f.up) > 20.0f) return "other";
  }
  return t ? "T" : a ? "A" : "other";
}

}  // namespace embody
