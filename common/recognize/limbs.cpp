// The limbs from their ends back: an arm from the hand, a leg from the foot, the names then say
// which bone of the chain is which when they can.
#include <algorithm>
#include <cmath>

#include <embody/recognize/body_geometry.hpp>
#include <embody/recognize/classifier_parts.hpp>

namespace embody::detail {
namespace {

// Upper and lower bone of a limb are of about the same length (0.55 to 1.8 times).
bool plausible_limb(const RigGraph& g, int upper, int lower, int end) {
  float a = g.dist(upper, lower), b = g.dist(lower, end);
  return a > 1e-6f && b >= 0.55f * a && b <= 1.8f * a;
}

// Whether c[k - 2] -> c[k - 1] -> c[k] looks like upper arm, forearm and hand: plausible lengths
// (forearms may be twice the upper arm on stylised rigs), and one of the two among the longest
// segments of the chain (not two finger bones).
bool arm_like(const RigGraph& g, const std::vector<int>& c, int k) {
  if (k < 2 || k >= static_cast<int>(c.size())) return false;
  float a = g.dist(c[k - 2], c[k - 1]), b = g.dist(c[k - 1], c[k]);
  float longest = 0.0f;
  for (size_t i = 1; i < c.size(); ++i) longest = std::max(longest, g.dist(c[i - 1], c[i]));
  return a > 1e-6f && b >= 0.55f * a && b <= 2.2f * a && std::max(a, b) >= 0.6f * longest;
}

// Whether the chain's last bone is the forearm, the arm without a hand bone (low-poly rigs whose
// hands are modelled into the forearm's mesh): upper arm and forearm are the long pair of about
// equal length, a hand is short next to them. With an end tip after the last bone its length is
// known: the last two bones make a longer such pair than the two before them. Without one, only
// when the bones before it are no upper arm and forearm (a clavicle less than half the upper arm).
// A last bone that carries fingers is a hand.
bool ends_at_forearm(const RigGraph& g, const std::vector<int>& c) {
  const int n = static_cast<int>(c.size());
  if (n < 2 || g.kids[c.back()].size() >= 2) return false;
  const float before = n >= 3 ? g.dist(c[n - 3], c[n - 2]) : 0.0f, last_but_one = g.dist(c[n - 2], c[n - 1]);
  const float last = g.reach[c.back()];
  // Two bones and nothing after them: a clavicle and an upper arm (an arm cut off) as well.
  if (last <= 1e-6f) return n >= 3 && !arm_like(g, c, n - 1) && last_but_one > 2.0f * before;
  bool pair = last >= 0.55f * last_but_one && last <= 1.8f * last_but_one;
  return pair && std::min(last_but_one, last) > std::min(before, last_but_one);
}

// Whether bone n carries finger chains: two or more pickable kids, each starting a plain chain
// (a kid that fans out again is a hand, the fingers on it).
bool carries_fingers(const RigGraph& g, int n) {
  int chains = 0;
  for (int k : g.kids[n]) {
    if (!g.pickable[k]) continue;
    for (int at = k; at >= 0;) {
      int next = -1, count = 0;
      for (int kk : g.kids[at])
        if (g.pickable[kk]) next = kk, ++count;
      if (count >= 2) return false;
      at = next;
    }
    ++chains;
  }
  return chains >= 2;
}

// The forearm of an arm without a hand bone whose fingers hang straight from it (low-poly rigs,
// the palm modelled into the forearm's mesh): the first bone that carries finger chains, when
// the way from it to the fingers' common start (their roots' mean) and the bone before it make
// the long pair of about equal length, longer than the pair before (a hand is short next to the
// forearm). Its index in `c`, -1 when the fingers hang from a hand.
int forearm_with_fingers(const RigGraph& g, const std::vector<int>& c) {
  for (size_t i = 1; i < c.size(); ++i) {
    if (!carries_fingers(g, c[i])) continue;
    vec3 start(0.0f);
    int roots = 0;
    for (int k : g.kids[c[i]])
      if (g.pickable[k]) start += g.pos(k), ++roots;
    const float last = glm::length(start / float(roots) - g.pos(c[i]));
    const float last_but_one = g.dist(c[i - 1], c[i]), before = i >= 2 ? g.dist(c[i - 2], c[i - 1]) : 0.0f;
    const bool pair = last >= 0.55f * last_but_one && last <= 1.8f * last_but_one;
    return pair && std::min(last_but_one, last) > std::min(before, last_but_one) ? static_cast<int>(i) : -1;
  }
  return -1;
}

// How far joint c[i] stands off the line of its neighbours, across `up` (the bend a side view
// shows), relative to the span of the two bones.
vec3 bend_at(const RigGraph& g, const std::vector<int>& c, int i, const vec3& up) {
  const vec3 a = g.pos(c[i - 1]), b = g.pos(c[i + 1]), ab = b - a;
  const float l2 = glm::dot(ab, ab);
  if (l2 < 1e-12f) return vec3(0.0f);
  const vec3 off = g.pos(c[i]) - (a + ab * (glm::dot(g.pos(c[i]) - a, ab) / l2));
  return flatten(off, up) / std::sqrt(l2);
}

// The thigh of a three-segment (digitigrade) leg, a mech's or a creature biped's: thigh, shin, a
// long metatarsus from a hock that bends the other way, then the foot at the ground. The thigh
// is the first long bone below the hip (a short hip socket bone before it is no slot); the knee,
// the joint after it, bends one way and the hock below it the other (a zig-zag a side view
// shows). A plain leg reaches the ground two bones after its thigh; a straight twist bone in the
// chain makes no bend. -1 when the leg is no such leg.
int three_segment_thigh(const RigGraph& g, const std::vector<int>& c, int foot, const vec3& up) {
  if (foot < 3) return -1;
  float longest = 0.0f;
  for (int i = 1; i <= foot; ++i) longest = std::max(longest, g.dist(c[i - 1], c[i]));
  int t = 0;
  while (t < foot && g.dist(c[t], c[t + 1]) < 0.35f * longest) ++t;
  if (foot - t != 3) return -1;
  for (int i = t + 1; i < foot; ++i)
    if (g.dist(c[i], c[i + 1]) < 0.35f * longest) return -1;
  const vec3 knee = bend_at(g, c, t + 1, up), hock = bend_at(g, c, t + 2, up);
  const bool zigzag = glm::length(knee) > 0.08f && glm::length(hock) > 0.08f &&
                      glm::dot(knee, hock) < -0.5f * glm::length(knee) * glm::length(hock);
  return zigzag ? t : -1;
}

}  // namespace

// An arm from its root below the chest: the hand is found from the end (the bone the fingers
// branch from, or the last bone), the names then say which bone is which when they can.
Arm find_arm(const RigGraph& g, int root) {
  Arm a;
  std::vector<int> all = g.main_chain(root);
  a.chain = pickable_only(g, all);
  const auto& c = a.chain;
  if (c.empty()) return a;
  // Structure: the hand is the first bone past the elbow whose kids fan out (fingers) and whose
  // reach is short next to the arm; else the last bone.
  int hand = static_cast<int>(c.size()) - 1;
  float along = 0.0f;
  for (size_t i = 1; i < c.size(); ++i) {
    along += g.dist(c[i - 1], c[i]);
    if (i >= 2 && g.kids[c[i]].size() >= 2 && g.reach[c[i]] < 0.6f * along) {
      hand = static_cast<int>(i);
      break;
    }
  }
  // Names: upper arm, then forearm, then hand, the clavicle before the upper arm.
  int nu = find_named(g, c, 0, {BonePart::upper_arm});
  int nl = nu >= 0 ? find_named(g, c, nu + 1, {BonePart::lower_arm}) : -1;
  int nh = nl >= 0 ? find_named(g, c, nl + 1, {BonePart::hand}) : -1;
  const int fan = forearm_with_fingers(g, c);
  const bool no_hand = fan >= 0 || (hand == static_cast<int>(c.size()) - 1 && ends_at_forearm(g, c));
  if (nu >= 0 && nl >= 0 && nh >= 0 && nh <= hand + 1) {
    a.upper = c[nu], a.lower = c[nl], a.hand = c[nh];
    int ns = find_named(g, c, 0, {BonePart::shoulder}, nu);
    if (ns >= 0) a.shoulder = c[ns];
    else if (nu >= 1) a.shoulder = c[nu - 1];
    return a;
  }
  // Names that end the chain at the forearm (or name the forearm the fingers hang from), or
  // lengths that do: no hand bone.
  const int end = fan >= 0 ? fan : static_cast<int>(c.size()) - 1;  // the forearm without a hand
  const bool named_no_hand = nu >= 0 && nl == end && (nl == fan || g.kids[c[nl]].size() < 2);
  if (named_no_hand || no_hand) {
    a.upper = named_no_hand ? c[nu] : c[end - 1];
    a.lower = c[end];
    int up = named_no_hand ? nu : end - 1;
    int ns = find_named(g, c, 0, {BonePart::shoulder}, up);
    if (ns >= 0) a.shoulder = c[ns];
    else if (up >= 1) a.shoulder = c[up - 1];
    return a;
  }
  // Upper arm and forearm are the long bones of about equal length: when the bones before the
  // hand found are not, the hand is the nearest bone back that makes them so (a wrist bone
  // before a hand bone, fingers hanging from a long forearm without a hand bone).
  // With no such pair at all, the pair of consecutive bones that are both longest.
  if (!arm_like(g, c, hand)) {
    int found = -1;
    for (int k = hand - 1; k >= 2 && found < 0; --k)
      if (arm_like(g, c, k)) found = k;
    if (found < 0) {
      float best = 0.0f;
      for (int k = 2; k < static_cast<int>(c.size()); ++k) {
        float both = std::min(g.dist(c[k - 2], c[k - 1]), g.dist(c[k - 1], c[k]));
        if (both > best) best = both, found = k;
      }
    }
    if (found >= 2) hand = found;
  }
  if (hand >= 2) {
    a.hand = c[hand], a.lower = c[hand - 1], a.upper = c[hand - 2];
    if (hand >= 3) a.shoulder = c[hand - 3];
  }
  return a;
}

// A leg from its root below the pelvis: the foot is the first bone near the ground (from the
// end), the names then say which bone is which when they can.
Leg find_leg(const RigGraph& g, int root, const vec3& up) {
  Leg l;
  std::vector<int> all = g.main_chain(root);
  l.chain = pickable_only(g, all);
  const auto& c = l.chain;
  if (c.empty()) return l;
  float low = height_of(g, all.front(), up);
  for (int n : all) low = std::min(low, height_of(g, n, up));
  const float top = height_of(g, c.front(), up) - low;
  // The ankle: the first bone in the lower third of the leg after which the chain turns forward
  // (toes), or the first one right at the ground.
  int foot = -1;
  for (size_t i = 2; i < c.size() && foot < 0; ++i) {
    float h = height_of(g, c[i], up) - low;
    if (h <= 0.12f * top) foot = static_cast<int>(i);
    auto at = std::find(all.begin(), all.end(), c[i]);
    if (h <= 0.35f * top && at + 1 != all.end()) {
      vec3 out = g.pos(*(at + 1)) - g.pos(c[i]);
      if (glm::length(out) > 1e-6f && std::abs(glm::dot(glm::normalize(out), up)) < 0.8f) foot = static_cast<int>(i);
    }
  }
  while (foot >= 3 && !plausible_limb(g, c[foot - 2], c[foot - 1], c[foot]) &&
         plausible_limb(g, c[foot - 3], c[foot - 2], c[foot - 1]))
    --foot;
  // A three-segment leg: the bones say more than names do (a zoologist's "ankle" is the hock,
  // the metatarsus below it is no foot; LABELING.md: the foot is the bone at the ground).
  if (int t = three_segment_thigh(g, c, foot, up); t >= 0) {
    l.thigh = c[t], l.calf = c[t + 1], l.foot = c[foot];
    if (foot + 1 < static_cast<int>(c.size())) l.toes = c[foot + 1];
    return l;
  }
  // Names: thigh ("leg" may be one), calf ("leg" may be one), foot (ankle first), toes ("foot"
  // after an ankle is the ball of the foot).
  int nt = find_named(g, c, 0, {BonePart::thigh, BonePart::leg});
  int nc = nt >= 0 ? find_named(g, c, nt + 1, {BonePart::calf, BonePart::leg}) : -1;
  int nf = nc >= 0 ? find_named(g, c, nc + 1, {BonePart::foot}) : -1;
  bool names_ok = nt >= 0 && nc >= 0 && nf >= 0 && height_of(g, c[nf], up) - low <= 0.3f * top;
  if (names_ok) {
    l.thigh = c[nt], l.calf = c[nc], l.foot = c[nf];
    int nx = find_named(g, c, nf + 1, {BonePart::toes, BonePart::foot});
    if (nx < 0 && nf + 1 < static_cast<int>(c.size())) nx = nf + 1;
    if (nx >= 0) l.toes = c[nx];
    return l;
  }
  if (nt >= 0 && nc >= 0 && nf < 0 && foot < 0) {  // a foot that is an end bone, or lives elsewhere
    l.thigh = c[nt], l.calf = c[nc];
    int end = all.back();
    if (end != l.calf && g.names[end].role == BoneRole::body && height_of(g, end, up) - low <= 0.15f * top)
      l.foot = end;
    return l;
  }
  if (foot >= 2) {
    l.foot = c[foot], l.calf = c[foot - 1], l.thigh = c[foot - 2];
    if (foot + 1 < static_cast<int>(c.size())) l.toes = c[foot + 1];
  } else if (c.size() >= 2 && foot < 0) {
    // No bone of the chain reaches the ground: the foot is an end bone there, or lives elsewhere.
    l.thigh = c[c.size() - 2], l.calf = c.back();
    int end = all.back();
    if (end != l.calf && g.names[end].role == BoneRole::body && height_of(g, end, up) - low <= 0.15f * top)
      l.foot = end;
  }
  return l;
}

// A foot parented elsewhere (IK rigs put it under the root): the pickable bone below the knee and
// roughly under it (a shin's length down, less than one aside), nearest to it, not already used; a
// foot name is preferred. A foot-named leaf there is a bone even without skin weight (low-poly
// bodies weight the foot to the shin): an end marker would not sit a shin's length below the knee.
int foot_from_end(const RigGraph& g, int thigh, int calf, const vec3& up, const std::vector<int>& used) {
  const float shin = std::max(g.dist(thigh, calf), 1e-6f);
  int best = -1;
  float best_score = 1e30f;
  for (size_t i = 0; i < g.sk.nodes.size(); ++i) {
    int n = static_cast<int>(i);
    const bool foot_leaf = g.member[n] && !g.cut[n] && g.names[n].role == BoneRole::body &&
                           g.names[n].part == BonePart::foot && g.is_leaf(n);
    if ((!g.pickable[n] && !foot_leaf) || std::find(used.begin(), used.end(), n) != used.end()) continue;
    if (g.sk.is_ancestor(n, calf) || g.sk.is_ancestor(calf, n)) continue;
    if (g.names[n].part != BonePart::foot && g.names[n].part != BonePart::unknown) continue;
    vec3 d = g.pos(n) - g.pos(calf);
    float drop = -glm::dot(d, up);
    float side = glm::length(flatten(d, up));
    if (drop < 0.5f * shin || drop > 1.6f * shin || side > 0.8f * shin) continue;
    float score = side + (g.names[n].part == BonePart::foot ? 0.0f : 0.2f * shin);
    if (score < best_score) best_score = score, best = n;
  }
  return best;
}

}  // namespace embody::detail
