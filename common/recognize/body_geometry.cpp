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

// The slot's node and the evidence that chose it travel together.
void swap_slots(HumanoidMap& m, Slot a) {
  std::swap(m.nodes[index(a)], m.nodes[index(mirror(a))]);
  std::swap(m.evidence[index(a)], m.evidence[index(mirror(a))]);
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

namespace {

// A facing cue: a direction on the ground plane and its weight (0: the cue does not show).
struct Cue {
  const char* name;
  vec3 dir{0.0f};
  float weight = 0.0f;
};

float clamp01(float x) { return std::clamp(x, 0.0f, 1.0f); }

// The part of `p` off the line a -> b.
vec3 off_line(const vec3& p, const vec3& a, const vec3& b) {
  vec3 ab = b - a;
  float l2 = glm::dot(ab, ab);
  if (l2 < 1e-12f) return vec3(0.0f);
  return p - (a + ab * (glm::dot(p - a, ab) / l2));
}

// The unit axis from the right to the left limb of a pair, on the ground plane (sign unknown).
vec3 lateral_axis(const RigGraph& g, const HumanoidMap& m, const vec3& up) {
  for (auto [l, r] : {std::pair{Slot::leftUpperLeg, Slot::rightUpperLeg}, std::pair{Slot::leftUpperArm, Slot::rightUpperArm}}) {
    if (m.node(l) < 0 || m.node(r) < 0) continue;
    vec3 d = flatten(g.pos(m.node(l)) - g.pos(m.node(r)), up);
    if (glm::length(d) > 1e-6f) return glm::normalize(d);
  }
  return vec3(0.0f);
}

vec3 across(const vec3& v, const vec3& lateral) { return v - lateral * glm::dot(v, lateral); }

// 1. Toes: the foot's farthest point beyond the ankle, projected on the ground plane.
Cue toes_cue(const RigGraph& g, const HumanoidMap& m, const vec3& up) {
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
    if (tip >= 0) toes += flatten(g.pos(tip) - g.pos(foot), up);
  }
  if (glm::length(toes) <= 0.01f * g.scale) return {"toes"};
  return {"toes", toes, 3.0f * clamp01(glm::length(toes) / (0.04f * g.scale))};
}

// 2. The face: eyes, jaw, nose in front of the head.
Cue face_cue(const RigGraph& g, const HumanoidMap& m, const vec3& up) {
  const int head = m.node(Slot::head);
  if (head < 0) return {"face"};
  vec3 sum(0.0f);
  int n = 0;
  for (int d : g.sk.descendants(head))
    if (g.names[d].role == BoneRole::face) sum += g.pos(d), ++n;
  if (n == 0) return {"face"};
  vec3 v = flatten(sum / float(n) - g.pos(head), up);
  if (glm::length(v) <= 0.005f * g.scale) return {"face"};
  return {"face", v, 3.0f * clamp01(glm::length(v) / (0.02f * g.scale))};
}

// The knee of one leg: on the path from the hips to the foot, below the leg's first bone (a hip
// socket is no knee), the highest joint between 30% and 85% of the hip's height above the foot
// that bends (more than 1% of its neighbours' span); without one, the joint there that bends most. A three-segment (digitigrade) leg's hock bends
// backward lower down: the knee above it is the one that bends forward. Returns the bend across
// `lateral` and its size relative to the span.
std::pair<vec3, float> knee_bend(const RigGraph& g, const HumanoidMap& m, bool left, const vec3& up, const vec3& lateral) {
  const int hips = m.node(Slot::hips), foot = m.node(left ? Slot::leftFoot : Slot::rightFoot);
  std::vector<vec3> p;
  for (int n : g.path(hips, foot))
    if (p.empty() || glm::length(g.pos(n) - p.back()) > 1e-3f * g.scale) p.push_back(g.pos(n));
  if (p.size() < 3) {  // a foot parented elsewhere: thigh, shin, foot as the slots say
    p.clear();
    for (Slot s : {Slot::leftUpperLeg, Slot::leftLowerLeg, Slot::leftFoot}) {
      int n = m.node(left ? s : side_slot(s, 1));
      if (n >= 0) p.push_back(g.pos(n));
    }
    if (p.size() < 3) return {vec3(0.0f), 0.0f};
    p.insert(p.begin(), p.front());
  }
  const float top = glm::dot(p.front(), up), low = glm::dot(p.back(), up);
  vec3 best(0.0f);
  float best_rel = 0.0f;
  for (size_t i = 2; i + 1 < p.size(); ++i) {  // p[1], the leg's first bone, is no knee
    float frac = (glm::dot(p[i], up) - low) / std::max(top - low, 1e-6f);
    if (frac < 0.3f || frac > 0.85f) continue;
    vec3 bend = across(flatten(off_line(p[i], p[i - 1], p[i + 1]), up), lateral);
    float rel = glm::length(bend) / std::max(glm::length(p[i + 1] - p[i - 1]), 1e-6f);
    if (rel > 0.01f) return {bend, rel};
    if (rel > best_rel) best_rel = rel, best = bend;
  }
  return {best, best_rel};
}

// 3. The knees bend forward.
Cue knees_cue(const RigGraph& g, const HumanoidMap& m, const vec3& up, const vec3& lateral) {
  if (m.node(Slot::hips) < 0) return {"knees"};
  vec3 sum(0.0f);
  float rel = 0.0f;
  for (bool left : {true, false}) {
    if (m.node(left ? Slot::leftFoot : Slot::rightFoot) < 0) continue;
    auto [bend, r] = knee_bend(g, m, left, up, lateral);
    sum += bend, rel += 0.5f * r;
  }
  if (glm::length(sum) <= 0.004f * g.scale) return {"knees"};
  return {"knees", sum, 2.0f * clamp01(rel / 0.03f)};
}

// 4. The elbows bend backward: the elbow behind the shoulder-hand line.
Cue elbows_cue(const RigGraph& g, const HumanoidMap& m, const vec3& up) {
  vec3 sum(0.0f);
  float rel = 0.0f;
  for (int side : {0, 1}) {
    int u = m.node(side_slot(Slot::leftUpperArm, side)), l = m.node(side_slot(Slot::leftLowerArm, side)),
        h = m.node(side_slot(Slot::leftHand, side));
    if (u < 0 || l < 0 || h < 0) continue;
    vec3 along = flatten(g.pos(h) - g.pos(u), up);
    along = glm::length(along) > 1e-6f ? glm::normalize(along) : vec3(0.0f);
    vec3 bend = across(flatten(off_line(g.pos(l), g.pos(u), g.pos(h)), up), along);
    sum -= bend;
    rel += 0.5f * glm::length(bend) / std::max(g.dist(u, h), 1e-6f);
  }
  if (glm::length(sum) <= 0.004f * g.scale) return {"elbows"};
  return {"elbows", sum, 1.5f * clamp01(rel / 0.03f)};
}

// 5. The thumbs: in a T or A pose the thumb sits in front of the other fingers.
Cue thumbs_cue(const RigGraph& g, const HumanoidMap& m, const vec3& up) {
  vec3 sum(0.0f);
  for (int side : {0, 1}) {
    int hand = m.node(side_slot(Slot::leftHand, side)), thumb = m.node(side_slot(Slot::leftThumb, side));
    if (hand < 0 || thumb < 0) continue;
    vec3 mean(0.0f);
    int n = 0;
    for (Slot f : {Slot::leftIndex, Slot::leftMiddle, Slot::leftRing, Slot::leftLittle})
      if (int r = m.node(side_slot(f, side)); r >= 0) mean += g.pos(r), ++n;
    if (n == 0) continue;
    vec3 along = flatten(mean / float(n) - g.pos(hand), up);
    along = glm::length(along) > 1e-6f ? glm::normalize(along) : vec3(0.0f);
    sum += across(flatten(off_line(g.pos(thumb), g.pos(hand), mean / float(n)), up), along);
  }
  if (glm::length(sum) <= 0.005f * g.scale) return {"thumbs"};
  return {"thumbs", sum, 2.0f * clamp01(glm::length(sum) / (0.03f * g.scale))};
}

// 6. The mesh's volume: more of the body's box in front of the hips (toes, belly, face) than
// behind. Weak (a backpack or a tail says otherwise): it never counts as a strong cue.
Cue mesh_cue(const RigGraph& g, const HumanoidMap& m, const vec3& up, const vec3& lateral) {
  const Bounds& b = g.sk.bounds;
  bool meshes = std::any_of(g.sk.nodes.begin(), g.sk.nodes.end(), [](const SkeletonNode& n) { return n.mesh >= 0; });
  if (!b.valid || !meshes || m.node(Slot::hips) < 0) return {"mesh"};
  vec3 v = across(flatten(0.5f * (b.min + b.max) - g.pos(m.node(Slot::hips)), up), lateral);
  float depth = glm::length(across(flatten(b.size(), up), lateral));
  if (glm::length(v) <= 0.02f * depth || depth < 1e-6f) return {"mesh"};
  return {"mesh", v, 0.5f * clamp01(glm::length(v) / (0.1f * depth))};
}

// Cues whose direction lies within 60 degrees of the axis vote for it or against it.
void vote(BodyFrame& f, const std::vector<Cue>& cues, vec3 axis) {
  float total = 0.0f;
  std::vector<std::pair<const Cue*, float>> said;
  for (const Cue& c : cues) {
    if (c.weight <= 0.0f) continue;
    float cos = glm::dot(glm::normalize(c.dir), axis);
    if (std::abs(cos) < 0.5f) continue;
    said.push_back({&c, cos});
    total += cos > 0 ? c.weight : -c.weight;
  }
  if (total < 0.0f) axis = -axis;
  float agree = 0.0f, against = 0.0f, best = 0.0f;
  std::string strong_for, strong_against;
  for (auto [c, cos] : said) {
    bool agrees = (cos > 0) == (total >= 0.0f);
    f.votes.push_back({c->name, c->weight, agrees});
    (agrees ? agree : against) += c->weight;
    if (agrees && c->weight > best) best = c->weight, f.facing_from = c->name;
    std::string& list = agrees ? strong_for : strong_against;
    if (c->weight >= 1.0f) list += (list.empty() ? "" : ", ") + std::string(c->name);
  }
  // The mesh alone is too weak to stand for a facing (names, when there are, decide then).
  f.facing_found = agree > 0.0f && f.facing_from != "mesh";
  f.confidence = f.facing_found ? clamp01((agree - against) / (agree + against)) * clamp01(agree / 2.0f) : 0.0f;
  // Low confidence: a strong cue disagrees and the winning side does not outweigh it 3 to 1.
  if (!strong_against.empty() && against * 3.0f > agree)
    f.disagreement = strong_against + " against " + (strong_for.empty() ? std::string("weaker cues") : strong_for);
  f.forward = axis;
}

}  // namespace

BodyFrame body_frame(const RigGraph& g, const HumanoidMap& m) {
  BodyFrame f;
  const int hips = m.node(Slot::hips), head = m.node(Slot::head);
  if (hips >= 0 && head >= 0) f.up = snap_to_axis(g.pos(head) - g.pos(hips), 30.0f);
  const vec3 lateral = lateral_axis(g, m, f.up);
  const std::vector<Cue> cues = {toes_cue(g, m, f.up),    face_cue(g, m, f.up),   knees_cue(g, m, f.up, lateral),
                                 thumbs_cue(g, m, f.up), elbows_cue(g, m, f.up), mesh_cue(g, m, f.up, lateral)};
  // The axis from the first cue that shows (the most telling first), snapped as before.
  vec3 fwd = flatten(vec3(0, 0, 1), f.up);
  if (glm::length(fwd) < 1e-3f) fwd = flatten(vec3(0, -1, 0), f.up);
  for (const Cue& c : cues)
    if (c.weight > 0.0f && std::string(c.name) != "mesh") {
      fwd = c.dir;
      break;
    }
  const vec3 axis = normalized_or(flatten(snap_to_axis(fwd, 25.0f), f.up), vec3(0, 0, 1));
  vote(f, cues, axis);
  if (f.facing_from.empty()) f.facing_from = "default";
  f.left = normalized_or(glm::cross(f.up, f.forward), vec3(1, 0, 0));
  return f;
}

float side_clarity(const RigGraph& g, const BodyFrame& f, const HumanoidMap& m, bool arms) {
  Slot l = arms ? Slot::leftUpperArm : Slot::leftUpperLeg;
  if (m.node(l) < 0 || m.node(mirror(l)) < 0) return 0.0f;
  vec3 d = g.pos(m.node(l)) - g.pos(m.node(mirror(l)));
  return clamp01(glm::dot(d, f.left) / std::max(glm::length(d), 1e-6f) / 0.5f);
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
