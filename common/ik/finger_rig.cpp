// build_finger_rig: the fingers' rest geometry in steps (take the chains, find the hand's frame and
// palm, give each finger its curl and spread axes, aim the thumb at the pinch), all in the model's
// rest world space; each axis is stored in its joint's parent frame at the end.
#include <embody/ik/finger_rig.hpp>

#include <algorithm>
#include <cmath>

namespace embody {

namespace {

constexpr float kHalfPi = 1.5707964f;
constexpr float kMaxCurl = kHalfPi;          // a finger joint at curl 255: a right angle, as hand-curls.js reads it
constexpr float kFingerSpread = 0.35f;       // 20 degrees at spread 127 (hand-curls.js: the same range)
constexpr float kThumbSpread = 0.44f;        // 25 degrees

// The pinch the thumb is aimed for: IWER's pinch hand pose as the web client converts it
// (assets/web/js/hand-curls.js; the same numbers are tests/data/hand_curls_pinch.json).
constexpr FingerCurl kPinchThumb{125, 29, -62};
constexpr FingerCurl kPinchIndex{203, 54, -14};

vec3 safe_normalize(const vec3& v, const vec3& fallback) {
  float l = glm::length(v);
  return l > 1e-8f ? v / l : fallback;
}
vec3 across(const vec3& v, const vec3& unit_axis) { return v - unit_axis * glm::dot(v, unit_axis); }
vec3 world(const Skeleton& sk, int n) { return sk.nodes[n].world_position(); }

// ---- 1. the chains ----------------------------------------------------------------------------

// One finger at rest, world space: its joints (base first) and where its tip is.
struct Chain {
  int finger = 0;
  std::vector<int> nodes;
  std::vector<vec3> points;   // the joints' positions, then the tip
  vec3 dir() const { return points.back() - points.front(); }
};

// A childless node without skin weight marks the tip (an end bone), it is no joint.
bool is_tip_marker(const SkeletonNode& n) { return n.children.empty() && n.weighted != 1; }

// The child that continues the chain: the one most in line with the last segment.
int next_in_chain(const Skeleton& sk, int node, const vec3& heading) {
  int best = -1;
  float best_dot = -2.0f;
  for (int c : sk.nodes[node].children) {
    vec3 d = world(sk, c) - world(sk, node);
    float dot = glm::dot(safe_normalize(d, vec3(0.0f)), heading);
    if (glm::length(d) > 1e-6f && dot > best_dot) best = c, best_dot = dot;
  }
  return best;
}

// The slot's node and up to two more down the chain; the tip is the next node's position, else
// the last segment carried on (a lone joint: half its distance from the hand again).
Chain take_chain(const Skeleton& sk, int first, int finger, const vec3& hand) {
  Chain c;
  c.finger = finger;
  vec3 heading = safe_normalize(world(sk, first) - hand, vec3(0, 0, 1));
  int n = first, after = -1;
  while (n >= 0) {
    c.nodes.push_back(n);
    after = next_in_chain(sk, n, heading);
    if (after < 0 || c.nodes.size() == static_cast<size_t>(kFingerJointsMax) || is_tip_marker(sk.nodes[after])) break;
    heading = safe_normalize(world(sk, after) - world(sk, n), heading);
    n = after;
  }
  for (int j : c.nodes) c.points.push_back(world(sk, j));
  const vec3 last = c.points.back();
  const vec3 before = c.points.size() > 1 ? c.points[c.points.size() - 2] : hand;
  c.points.push_back(after >= 0 ? world(sk, after) : last + (last - before) * (c.points.size() > 2 ? 0.8f : 0.5f));
  return c;
}

// ---- 2. the hand's frame ----------------------------------------------------------------------

// One hand at rest, world space: where it starts, the way the fingers point, the thumb's side
// across them, the palm's facing, and its length (wrist to the farthest fingertip).
struct Hand {
  vec3 origin{0.0f}, along{0, 0, 1}, thumb_side{1, 0, 0}, palm{0, -1, 0};
  float size = 0.1f;
};

const Chain* find_finger(const std::vector<Chain>& chains, int finger) {
  for (const Chain& c : chains)
    if (c.finger == finger) return &c;
  return nullptr;
}

// The fingers' way: the mean direction from the hand to the knuckles (thumb excluded), else along
// the forearm.
vec3 fingers_along(const std::vector<Chain>& chains, const vec3& origin, const vec3& forearm) {
  vec3 sum(0.0f);
  for (const Chain& c : chains)
    if (c.finger > 0) sum += safe_normalize(c.points.front() - origin, safe_normalize(c.dir(), vec3(0.0f)));
  vec3 along = safe_normalize(sum, forearm);
  return glm::dot(along, forearm) < 0.0f ? forearm : along;
}

// The palm faces along along x thumb on a left hand, thumb x along on a right one. The thumb's side
// comes from the thumb, else from the index (or middle) beside the little (or ring) finger;
// without either the palm is taken to face down and in, toward the body (a T or A pose, arms down).
void find_palm(const std::vector<Chain>& chains, const HumanoidMap& map, int side, Hand& h) {
  vec3 t(0.0f);
  if (const Chain* th = find_finger(chains, 0)) t = across(th->points.front() + th->points.back() - 2.0f * h.origin, h.along);
  if (glm::length(t) < 0.05f * h.size) {
    const Chain* a = find_finger(chains, 1) ? find_finger(chains, 1) : find_finger(chains, 2);
    const Chain* b = find_finger(chains, 4) ? find_finger(chains, 4) : find_finger(chains, 3);
    if (a && b && a != b) t = across(a->points.front() - b->points.front(), h.along);
  }
  if (glm::length(t) >= 0.02f * h.size) {
    h.thumb_side = glm::normalize(t);
    h.palm = side == 0 ? glm::cross(h.along, h.thumb_side) : glm::cross(h.thumb_side, h.along);
    return;
  }
  const vec3 lateral_left = glm::cross(map.up, map.forward);
  const vec3 medial = side == 0 ? -lateral_left : lateral_left;
  h.palm = safe_normalize(across(medial - map.up, h.along), -map.up);
  h.thumb_side = side == 0 ? glm::cross(h.palm, h.along) : glm::cross(h.along, h.palm);
}

Hand measure_hand(const Skeleton& sk, const HumanoidMap& map, int side, const std::vector<Chain>& chains) {
  Hand h;
  const int hand = map.node(side_slot(Slot::leftHand, side)), forearm = map.node(side_slot(Slot::leftLowerArm, side));
  vec3 knuckles(0.0f);
  for (const Chain& c : chains) knuckles += c.points.front() / static_cast<float>(chains.size());
  h.origin = hand >= 0 ? world(sk, hand) : knuckles;  // fingers on the forearm: they start together
  const vec3 elbow = forearm >= 0 ? world(sk, forearm) : h.origin - map.up;
  const vec3 forearm_dir = safe_normalize(h.origin - elbow, safe_normalize(knuckles - elbow, -map.up));
  h.along = fingers_along(chains, h.origin, forearm_dir);
  h.size = 0.0f;
  for (const Chain& c : chains) h.size = std::max(h.size, glm::length(c.points.back() - h.origin));
  if (h.size < 1e-6f) h.size = 0.3f * glm::length(h.origin - elbow) + 1e-3f;
  find_palm(chains, map, side, h);
  return h;
}

// ---- 3. axes ----------------------------------------------------------------------------------

// A chain's joints in world space: one curl axis for the whole finger (its joints hinge in one
// plane), the base joint's spread axis about the palm's normal.
struct WorldFinger {
  vec3 curl_axis{1, 0, 0};
  std::vector<float> open;           // per joint, 0 when the rest pose does not bend it
  float base_max = kMaxCurl, tip_max = kMaxCurl;
  vec3 spread_axis{0.0f};
  float spread_max = 0.0f;
};

// Positions of a chain's joints and tip after its curls: each joint turns what lies past it about
// its axis as the turns above it carried it (pose_fingers without the node tree).
std::vector<vec3> posed_points(const Chain& c, const WorldFinger& w, const FingerCurl& curl) {
  std::vector<vec3> p = c.points;
  quat carried(1, 0, 0, 0);
  for (size_t j = 0; j < c.nodes.size(); ++j) {
    const float open = j < w.open.size() ? w.open[j] : 0.0f;
    const float angle = open + (j == 0 ? curl.base * w.base_max : curl.tip * w.tip_max) / 255.0f;
    quat turn = glm::angleAxis(angle, carried * w.curl_axis);
    if (j == 0) turn = glm::angleAxis(std::max<int>(curl.spread, -127) / 127.0f * w.spread_max, w.spread_axis) * turn;
    for (size_t k = j + 1; k < p.size(); ++k) p[k] = p[j] + turn * (p[k] - p[j]);
    carried = turn * carried;
  }
  return p;
}

// The turn from u to v about `axis` (both seen across it), + toward the palm.
float bend_about(const vec3& u, const vec3& v, const vec3& axis) {
  const vec3 a = across(u, axis), b = across(v, axis);
  return std::atan2(glm::dot(glm::cross(a, b), axis), glm::dot(a, b));
}

// A rest pose that already curls a finger (a grip, a relaxed hand) is opened at curl 0: each joint
// bent toward the palm gets that bend back, so curl 0 is a straight finger on every avatar.
std::vector<float> opening(const Chain& c, const vec3& dir, const vec3& axis) {
  std::vector<float> open;
  vec3 before = dir;
  for (size_t j = 0; j < c.nodes.size(); ++j) {
    const vec3 seg = c.points[j + 1] - c.points[j];
    open.push_back(-std::max(0.0f, bend_about(before, seg, axis)));
    before = seg;
  }
  return open;
}

// A finger curls about dir x palm (a positive turn brings it toward the palm), dir being the way
// from the wrist to its knuckle (the finger's own way may already be curled), and spreads about
// the palm's normal, + away from the middle finger (the middle finger itself: toward the thumb).
WorldFinger finger_axes(const Chain& c, const Hand& h, const std::vector<Chain>& chains) {
  WorldFinger w;
  const vec3 knuckle = c.points.front() - h.origin;
  const vec3 dir = glm::length(knuckle) > 0.2f * h.size ? glm::normalize(knuckle) : safe_normalize(c.dir(), h.along);
  vec3 axis = glm::cross(dir, h.palm);
  w.curl_axis = glm::length(axis) > 0.1f ? glm::normalize(axis) : glm::normalize(glm::cross(h.along, h.palm));
  if (c.finger > 0) w.open = opening(c, dir, w.curl_axis);
  vec3 away = c.finger >= 3 ? -h.thumb_side : h.thumb_side;
  if (const Chain* middle = find_finger(chains, 2); c.finger == 0 && middle)
    away = safe_normalize(across(c.points.front() - middle->points.front(), dir), h.thumb_side);
  w.spread_axis = safe_normalize(across(h.palm, dir), h.palm);
  if (glm::dot(glm::cross(w.spread_axis, dir), away) < 0.0f) w.spread_axis = -w.spread_axis;
  w.spread_max = c.finger == 0 ? kThumbSpread : kFingerSpread;
  return w;
}

// ---- 4. the thumb -----------------------------------------------------------------------------

// The thumb opposes: it turns across the palm toward where the index tip is in a pinch (the
// middle's, without an index; a point in front of the palm, without both), and its base's range is
// what brings the pinch's thumb curl closest to that point. The reach is the avatar's own.
void aim_thumb(const Chain& thumb, const Hand& h, const std::vector<Chain>& chains, WorldFinger& w) {
  vec3 target = h.origin + h.along * (0.5f * h.size) + h.palm * (0.3f * h.size);
  const Chain* partner = find_finger(chains, 1) ? find_finger(chains, 1) : find_finger(chains, 2);
  if (partner) target = posed_points(*partner, finger_axes(*partner, h, chains), kPinchIndex).back();
  const vec3 base = thumb.points.front();
  const vec3 axis = glm::cross(thumb.points.back() - base, target - base);
  if (glm::length(axis) > 1e-6f * h.size * h.size) w.curl_axis = glm::normalize(axis);
  float best_angle = 0.0f, best = INFINITY;
  for (int deg = 0; deg <= 180; ++deg) {
    WorldFinger trial = w;
    trial.base_max = deg * (kHalfPi / 90.0f) * 255.0f / kPinchThumb.base;
    const float miss = glm::length(posed_points(thumb, trial, kPinchThumb).back() - target);
    if (miss < best) best = miss, best_angle = trial.base_max;
  }
  w.base_max = std::clamp(best_angle, 0.2f, 3.0f);
}

// ---- 5. into the parents' frames --------------------------------------------------------------

// A world axis as the parent frame sees it; a mirroring parent turns the other way, so the axis
// flips with it.
vec3 to_parent(const Skeleton& sk, int node, const vec3& world_axis) {
  const int parent = sk.nodes[node].parent;
  if (parent < 0 || glm::length(world_axis) < 1e-6f) return world_axis;
  const glm::mat3 linear(sk.nodes[parent].rest_world);
  const vec3 local = safe_normalize(glm::inverse(linear) * world_axis, world_axis);
  return glm::determinant(linear) < 0.0f ? -local : local;
}

FingerChain publish(const Skeleton& sk, const Chain& c, const WorldFinger& w) {
  FingerChain out;
  out.finger = c.finger;
  for (size_t j = 0; j < c.nodes.size(); ++j) {
    FingerJoint joint;
    joint.node = c.nodes[j];
    joint.curl_axis = to_parent(sk, joint.node, w.curl_axis);
    joint.max_curl = j == 0 ? w.base_max : w.tip_max;
    joint.open = j < w.open.size() ? w.open[j] : 0.0f;
    if (j == 0) {
      joint.spread_axis = to_parent(sk, joint.node, w.spread_axis);
      joint.max_spread = w.spread_max;
    }
    out.joints.push_back(joint);
  }
  return out;
}

std::vector<FingerChain> build_side(const Skeleton& sk, const HumanoidMap& map, int side) {
  const int n_nodes = static_cast<int>(sk.nodes.size());
  const int hand = map.node(side_slot(Slot::leftHand, side)), forearm = map.node(side_slot(Slot::leftLowerArm, side));
  const int holder = hand >= 0 ? hand : forearm;
  if (holder < 0 || holder >= n_nodes) return {};
  std::vector<Chain> chains;
  for (int f = 0; f < kFingerCount; ++f) {
    const int first = map.nodes[side_index(Slot::leftThumb, side) + f];
    if (first >= 0 && first < n_nodes) chains.push_back(take_chain(sk, first, f, world(sk, holder)));
  }
  if (chains.empty()) return {};
  const Hand h = measure_hand(sk, map, side, chains);
  std::vector<FingerChain> out;
  for (const Chain& c : chains) {
    WorldFinger w = finger_axes(c, h, chains);
    if (c.finger == 0) aim_thumb(c, h, chains, w);
    out.push_back(publish(sk, c, w));
  }
  return out;
}

}  // namespace

FingerRig build_finger_rig(const Skeleton& skeleton, const HumanoidMap& map) {
  FingerRig rig;
  if (!map.humanoid) return rig;
  for (int side = 0; side < 2; ++side) rig.sides[side] = build_side(skeleton, map, side);
  return rig;
}

void pose_fingers(const FingerRig& rig, const Skeleton& skeleton, int side, const HandCurls& curls,
                  std::vector<FingerRotation>& out) {
  for (const FingerChain& c : rig.sides[side]) {
    const FingerCurl& curl = curls[c.finger];
    for (size_t j = 0; j < c.joints.size(); ++j) {
      const FingerJoint& joint = c.joints[j];
      const float amount = (j == 0 ? curl.base : curl.tip) / 255.0f;
      quat turn = glm::angleAxis(joint.open + amount * joint.max_curl, joint.curl_axis);
      if (joint.max_spread > 0.0f)
        turn = glm::angleAxis(std::max<int>(curl.spread, -127) / 127.0f * joint.max_spread, joint.spread_axis) * turn;
      out.push_back({joint.node, glm::normalize(turn * skeleton.nodes[joint.node].rest.rotation)});
    }
  }
}

}  // namespace embody
