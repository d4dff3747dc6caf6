// The `full` strategy: structure finds the body (pelvis, chest, limbs from their ends), names
// say which bone of a chain is which, geometry decides up, facing and the anatomical sides.
// classify_full, at the end, reads as numbered steps (Godot's auto-mapping style); each step is a
// named function above it, the shape tests (pelvis_split, chest_split, find_arm, ...) above those.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <optional>

#include <embody/recognize/body_geometry.hpp>
#include <embody/recognize/classifier_internal.hpp>

namespace embody::detail {
namespace {

using Parts = std::initializer_list<BonePart>;

bool part_in(const RigGraph& g, int n, Parts parts) {
  return std::find(parts.begin(), parts.end(), g.names[n].part) != parts.end();
}

std::vector<int> pickable_only(const RigGraph& g, const std::vector<int>& chain) {
  std::vector<int> out;
  for (int n : chain)
    if (g.pickable[n]) out.push_back(n);
  return out;
}

// First index >= from whose name is one of `parts`; -1 when none.
int find_named(const RigGraph& g, const std::vector<int>& chain, size_t from, Parts parts, size_t until = SIZE_MAX) {
  for (size_t i = from; i < chain.size() && i < until; ++i)
    if (part_in(g, chain[i], parts)) return static_cast<int>(i);
  return -1;
}

// The side most names along a chain state (none when they do not agree or say nothing).
NameSide chain_side(const RigGraph& g, const std::vector<int>& chain) {
  int l = 0, r = 0;
  for (int n : chain) {
    l += g.names[n].side == NameSide::left;
    r += g.names[n].side == NameSide::right;
  }
  return l > r ? NameSide::left : r > l ? NameSide::right : NameSide::none;
}

// How many of the first few bones of a branch carry one of `parts` in their names.
int named_in_branch(const RigGraph& g, int root, Parts parts, int depth_limit) {
  int hits = 0, seen = 0;
  for (int n : g.main_chain(root)) {
    if (seen++ >= depth_limit) break;
    hits += part_in(g, n, parts);
  }
  return hits;
}

float height_of(const RigGraph& g, int n, const vec3& up) { return glm::dot(g.pos(n), up); }

constexpr std::initializer_list<BonePart> kSpineWords = {BonePart::spine, BonePart::chest, BonePart::neck,
                                                         BonePart::head};
constexpr std::initializer_list<BonePart> kLegWords = {BonePart::thigh, BonePart::leg, BonePart::calf,
                                                       BonePart::foot, BonePart::hip_bone};
constexpr std::initializer_list<BonePart> kArmWords = {BonePart::shoulder, BonePart::upper_arm,
                                                       BonePart::lower_arm, BonePart::hand};

struct PelvisSplit {
  int node = -1, spine = -1;
  int legs[2] = {-1, -1};
  vec3 up{0, 1, 0};    // the up it was found with
  bool grounded = false;  // both legs reach the lowest point of the body
  float down = 0.0f;      // how straight down the legs point along `up` (1: straight)
  float score = 0.0f;  // the shortest of the three branches
};

// Up at a candidate split `n`: the file's own (glTF is +Y up), else the way the spine starts
// (the first bone of its main chain clearly away from `n`); nullopt when the spine does not leave.
std::optional<vec3> up_at_split(const RigGraph& g, int n, int spine, const std::optional<vec3>& up) {
  if (up) return *up;
  vec3 along(0.0f);
  for (int c : g.main_chain(spine))
    if (g.dist(n, c) >= 0.05f * g.scale) {
      along = glm::normalize(g.pos(c) - g.pos(n));
      break;
    }
  if (glm::length(along) < 0.5f) return std::nullopt;
  return along;
}

// Whether `n` is where a spine and two legs part: it carries most of the body (a hand whose
// fingers branch far from the wrist has three long branches too, but few bones), the spine is the
// branch with the most bones (arms and head included; a spine name wins), the legs the two
// longest others (leg names win); along `up` (nullopt: the way the spine starts) both legs drop
// (their ends below, or on the ground) and the spine rises.
std::optional<PelvisSplit> pelvis_split(const RigGraph& g, int n, const std::optional<vec3>& up, int via = -1) {
  const int total = *std::max_element(g.count.begin(), g.count.end());
  if (!g.member[n] || g.count[n] * 2 < total) return std::nullopt;
  if (via < 0 && g.kids[n].size() == 2) {
    // Two kids: the legs may hang from a short pelvis bone below (DAZ hip -> pelvis, CC3 Hip ->
    // Pelvis, MMD センター -> 下半身); `n` is still where legs and spine part.
    std::optional<PelvisSplit> best;
    for (int k : g.kids[n])
      if (g.kids[k].size() >= 2)
        if (auto p = pelvis_split(g, n, up, k); p && (!best || p->score > best->score)) best = p;
    return best;
  }
  if (via < 0 && g.kids[n].size() < 3) return std::nullopt;
  std::vector<int> branches = g.kids_by_reach(n);
  PelvisSplit p;
  p.node = n;
  std::vector<int> legs;
  if (via >= 0) {
    p.spine = g.kids[n][0] == via ? g.kids[n][1] : g.kids[n][0];
    legs = g.kids_by_reach(via);
  } else {
    p.spine = *std::max_element(branches.begin(), branches.end(), [&](int a, int b) {
      bool na = named_in_branch(g, a, kSpineWords, 3) > 0, nb = named_in_branch(g, b, kSpineWords, 3) > 0;
      if (na != nb) return nb;
      return g.count[a] < g.count[b];
    });
    for (int b : branches)
      if (b != p.spine) legs.push_back(b);
  }
  std::stable_sort(legs.begin(), legs.end(), [&](int a, int b) {
    bool na = named_in_branch(g, a, kLegWords, 3) > 0, nb = named_in_branch(g, b, kLegWords, 3) > 0;
    if (na != nb) return na;
    return g.branch_reach(n, a) > g.branch_reach(n, b);
  });
  if (legs.size() < 2) return std::nullopt;
  const std::optional<vec3> split_up = up_at_split(g, n, p.spine, up);
  if (!split_up) return std::nullopt;
  const vec3 along = *split_up;
  float body_low = 1e30f, body_high = -1e30f;
  for (size_t d = 0; d < g.sk.nodes.size(); ++d) {
    if (!g.member[d] || g.cut[d]) continue;
    body_low = std::min(body_low, height_of(g, static_cast<int>(d), along));
    body_high = std::max(body_high, height_of(g, static_cast<int>(d), along));
  }
  p.up = along;
  const float here = height_of(g, n, along);
  float spine_top = height_of(g, p.spine, along);
  for (int d : g.sk.descendants(p.spine))
    if (!g.cut[d]) spine_top = std::max(spine_top, height_of(g, d, along));
  for (int i = 0; i < 2; ++i) {
    p.legs[i] = legs[i];
    vec3 leg_dir = glm::normalize(g.pos(g.main_chain(legs[i]).back()) - g.pos(n) + vec3(1e-12f));
    // (End points outside the rig count: a leg bone's tail node marks where it ends.)
    float leg_low = height_of(g, legs[i], along);
    for (int d : g.sk.descendants(legs[i]))
      if (!g.cut[d]) leg_low = std::min(leg_low, height_of(g, d, along));
    // A leg in a stride leans away from straight down, but its foot still touches the ground.
    bool down = glm::dot(leg_dir, along) < -0.3f;
    bool grounded = leg_low - body_low <= 0.05f * (body_high - body_low);
    // The spine rises at least a third as far as the legs drop (a chest with hanging arms has
    // only a short neck and head above it).
    bool rises = spine_top - here >= 0.35f * (here - leg_low);
    bool drops = here - leg_low >= 0.08f * (body_high - body_low);
    if ((!down && !grounded) || !rises || !drops) return std::nullopt;
    p.grounded = i == 0 ? grounded : p.grounded && grounded;
    p.down -= 0.5f * glm::dot(leg_dir, along);
  }
  p.score = std::min({g.branch_reach(n, p.spine), g.branch_reach(n, p.legs[0]), g.branch_reach(n, p.legs[1])});
  return p;
}

// Legs on the ground first, then the longer shortest branch; for the same bone tried with two
// ups, the up along which the legs hang straighter.
bool better_split(const PelvisSplit& a, const PelvisSplit& b) {
  if (a.grounded != b.grounded) return a.grounded;
  if (a.node == b.node) return a.down > b.down + 1e-3f;
  return a.score > b.score * 1.0001f;
}

struct ChestSplit {
  int node = -1, head = -1;
  int arms[2] = {-1, -1};
  float score = 0.0f;
};

// Whether `n` is where the arms and the head part: the head is the branch that rises highest (a
// neck/head name wins), the arms the two longest others (arm names with sides win, and named
// arms outscore a longer unnamed pair such as hair or a cape).
std::optional<ChestSplit> chest_split(const RigGraph& g, int n, const vec3& up) {
  if (g.kids[n].size() < 3) return std::nullopt;
  ChestSplit c;
  c.node = n;
  float best = -1e30f;
  for (int k : g.kids[n]) {
    float top = height_of(g, k, up);
    for (int d : g.subtree(k)) top = std::max(top, height_of(g, d, up));
    if (named_in_branch(g, k, {BonePart::neck, BonePart::head}, 2) > 0) top += 1e6f;
    if (top > best) best = top, c.head = k;
  }
  auto named_arm = [&](int k) { return named_in_branch(g, k, kArmWords, 2) > 0 && g.names[k].side != NameSide::none; };
  std::vector<int> arms;
  for (int k : g.kids_by_reach(n))
    if (k != c.head) arms.push_back(k);
  std::stable_sort(arms.begin(), arms.end(), [&](int a, int b) { return named_arm(a) && !named_arm(b); });
  c.arms[0] = arms[0];
  c.arms[1] = arms[1];
  c.score = std::min(g.branch_reach(n, arms[0]), g.branch_reach(n, arms[1])) *
            (named_arm(arms[0]) && named_arm(arms[1]) ? 4.0f : 1.0f);
  return c;
}

// The head on the path from the chest up to the highest bone, when no name says it: the first
// bone where face or hair bones fan out (two kids or more: eyes), else the last bone unless that is
// an end marker (a bone with at most one kid, reached by a segment much longer than the one
// before it: the head top, not the short neck-to-head step).
int head_on_path(const RigGraph& g, int chest, const std::vector<int>& p) {
  for (size_t i = 0; i + 1 < p.size(); ++i) {
    int fan = 0;
    for (int k : g.kids[p[i]]) fan += g.pickable[k];
    if (fan >= 2) return static_cast<int>(i);
  }
  int last = static_cast<int>(p.size()) - 1;
  if (last >= 1 && g.kids[p[last]].size() <= 1) {
    float step = g.dist(p[last - 1], p[last]);
    float before = g.dist(last >= 2 ? p[last - 2] : chest, p[last - 1]);
    if (step >= 1.5f * before) --last;
  }
  return last;
}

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

struct Arm {
  int shoulder = -1, upper = -1, lower = -1, hand = -1;
  std::vector<int> chain;  // pickable, root first
};

struct Leg {
  int thigh = -1, calf = -1, foot = -1, toes = -1;
  std::vector<int> chain;
};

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
  if (nu >= 0 && nl >= 0 && nh >= 0 && nh <= hand + 1) {
    a.upper = c[nu], a.lower = c[nl], a.hand = c[nh];
    int ns = find_named(g, c, 0, {BonePart::shoulder}, nu);
    if (ns >= 0) a.shoulder = c[ns];
    else if (nu >= 1) a.shoulder = c[nu - 1];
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
// roughly under it (a shin's length down, less than one aside), nearest to it, not already used; a foot name is preferred.
int foot_from_end(const RigGraph& g, int thigh, int calf, const vec3& up, const std::vector<int>& used) {
  const float shin = std::max(g.dist(thigh, calf), 1e-6f);
  int best = -1;
  float best_score = 1e30f;
  for (size_t i = 0; i < g.sk.nodes.size(); ++i) {
    int n = static_cast<int>(i);
    if (!g.pickable[n] || std::find(used.begin(), used.end(), n) != used.end()) continue;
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

std::vector<int> pickable_kids(const RigGraph& g, int n) {
  std::vector<int> out;
  for (int k : g.kids[n])
    if (g.pickable[k]) out.push_back(k);
  return out;
}

bool names_finger_kind(const RigGraph& g, int n) {
  return g.names[n].part >= BonePart::thumb && g.names[n].part <= BonePart::little;
}

// Where the fingers fan out: the hand, a generic palm bone below it ("FingerBase"), or the
// forearm when the hand is one of several palm bones hanging from it. The chains' roots there.
std::vector<int> finger_roots(const RigGraph& g, int hand) {
  std::vector<int> roots = pickable_kids(g, hand);
  while (roots.size() == 1 && !names_finger_kind(g, roots[0]) && pickable_kids(g, roots[0]).size() >= 2)
    roots = pickable_kids(g, roots[0]);
  if (roots.size() < 2) {
    int parent = g.sk.nodes[hand].parent;
    if (parent >= 0 && g.member[parent] && pickable_kids(g, parent).size() >= 3) roots = pickable_kids(g, parent);
  }
  return roots;
}

// The kind of a chain (0 thumb .. 4 little, -1 unnamed) and the bone that carries it: a generic
// first bone (metacarpal, palm) with one kid lets the kid say the kind, and the kid is then the
// finger's first bone (`n` moves to it).
int finger_kind(const RigGraph& g, int& n) {
  int at = n;
  for (int depth = 0; depth < 2 && at >= 0; ++depth) {
    if (names_finger_kind(g, at)) {
      n = at;
      return static_cast<int>(g.names[at].part) - static_cast<int>(BonePart::thumb);
    }
    at = g.kids[at].size() == 1 && g.pickable[g.kids[at][0]] ? g.kids[at][0] : -1;
  }
  return -1;
}

using FingerSlots = std::array<int, 5>;  // thumb, index, middle, ring, little: the first bone, -1

// The thumb when no name says thumb: the chain farthest from the other chains (roots and tips);
// a Biped-style number 0 is the thumb too. It leaves `rest`.
void thumb_by_geometry(const RigGraph& g, std::vector<int>& rest, FingerSlots& slot) {
  std::vector<int> all = rest;
  for (int i = 1; i < 5; ++i)
    if (slot[i] >= 0) all.push_back(slot[i]);
  int thumb = -1;
  float best = -1.0f;
  for (int r : rest) {
    float sum = 0.0f;
    for (int o : all)
      if (o != r) sum += glm::length(g.pos(r) - g.pos(o)) + glm::length(g.pos(g.main_chain(r).back()) - g.pos(g.main_chain(o).back()));
    if (sum > best) best = sum, thumb = r;
  }
  for (int r : rest)
    if (g.names[r].part == BonePart::finger && g.names[r].number == 0) thumb = r;
  slot[0] = thumb;
  rest.erase(std::find(rest.begin(), rest.end(), thumb));
}

// The unnamed fingers in order from the index on: by their finger number when all are numbered
// fingers ("Finger1".."Finger4", "Digit21"), else across the knuckles from the thumb's side (the
// side of the fingers' line, hand -> mean finger, where the thumb is).
void order_fingers(const RigGraph& g, int hand, const FingerSlots& slot, std::vector<int>& rest) {
  bool numbered = std::all_of(rest.begin(), rest.end(), [&](int r) {
    return g.names[r].number >= 0 && g.names[r].part == BonePart::finger;
  });
  if (numbered) {
    std::stable_sort(rest.begin(), rest.end(), [&](int a, int b) { return g.names[a].number < g.names[b].number; });
    return;
  }
  if (slot[0] < 0) return;
  auto where = [&](int r) {  // a finger's root and next bone, averaged
    const auto& k = g.kids[r];
    return k.empty() ? g.pos(r) : 0.5f * (g.pos(r) + g.pos(k[0]));
  };
  vec3 mean(0.0f);
  for (int r : rest) mean += where(r);
  mean /= float(rest.size());
  const vec3 h = g.pos(hand);
  vec3 along = mean - h;
  along = glm::length(along) > 1e-9f ? glm::normalize(along) : vec3(0, 0, 1);
  vec3 thumb_side = where(slot[0]) - h;
  thumb_side -= along * glm::dot(thumb_side, along);
  std::stable_sort(rest.begin(), rest.end(), [&](int a, int b) {
    return glm::dot(where(a) - h, thumb_side) > glm::dot(where(b) - h, thumb_side);
  });
}

// The ordered unnamed fingers take the free slots; of fewer than four, index and middle come
// first, and of three the outermost is the little one.
void fill_free_fingers(const std::vector<int>& rest, FingerSlots& slot) {
  std::vector<int> free_slots;
  for (int i = 1; i < 5; ++i)
    if (slot[i] < 0) free_slots.push_back(i);
  if (rest.size() == 3 && free_slots.size() == 4) free_slots = {1, 2, 4};
  for (size_t i = 0; i < rest.size() && i < free_slots.size(); ++i) slot[free_slots[i]] = rest[i];
}

// Finger chains of one hand, assigned to thumb..little: names first (thumb, index, ...), then a
// Biped-style number (Finger0..4), then geometry (the thumb stands apart, the others in a row).
void find_fingers(const RigGraph& g, int hand, bool left, HumanoidMap& m) {
  const std::vector<int> roots = finger_roots(g, hand);
  if (roots.size() < 2) return;
  FingerSlots slot{-1, -1, -1, -1, -1};
  std::vector<int> rest;  // chains no name assigns
  for (int r : roots) {
    int first = r;
    int k = finger_kind(g, first);
    if (k >= 0 && slot[k] < 0) slot[k] = first;
    else rest.push_back(r);
  }
  if (!rest.empty()) {
    if (slot[0] < 0 && rest.size() + 4 - std::count(slot.begin() + 1, slot.end(), -1) >= 2) thumb_by_geometry(g, rest, slot);
    order_fingers(g, hand, slot, rest);
    fill_free_fingers(rest, slot);
  }
  const Slot base = left ? Slot::leftThumb : Slot::rightThumb;
  for (int i = 0; i < 5; ++i) m.nodes[index(base) + i] = slot[i];
}

void set_arm(HumanoidMap& m, const Arm& a, bool left) {
  m.nodes[index(left ? Slot::leftShoulder : Slot::rightShoulder)] = a.shoulder;
  m.nodes[index(left ? Slot::leftUpperArm : Slot::rightUpperArm)] = a.upper;
  m.nodes[index(left ? Slot::leftLowerArm : Slot::rightLowerArm)] = a.lower;
  m.nodes[index(left ? Slot::leftHand : Slot::rightHand)] = a.hand;
}

void set_leg(HumanoidMap& m, const Leg& l, bool left) {
  m.nodes[index(left ? Slot::leftUpperLeg : Slot::rightUpperLeg)] = l.thigh;
  m.nodes[index(left ? Slot::leftLowerLeg : Slot::rightLowerLeg)] = l.calf;
  m.nodes[index(left ? Slot::leftFoot : Slot::rightFoot)] = l.foot;
  m.nodes[index(left ? Slot::leftToes : Slot::rightToes)] = l.toes;
}

HumanoidMap refuse(HumanoidMap m, std::string why) {
  m.humanoid = false;
  m.reason = std::move(why);
  m.nodes.fill(-1);
  return m;
}

// Geometry and sanity checks shared by the VRM path and the structural path: the frame, the
// anatomical sides, a body that stands on its legs, the required slots, the pose.
HumanoidMap settle(const RigGraph& g, HumanoidMap m, bool arms_named, bool legs_named) {
  BodyFrame f = body_frame(g, m);
  // Without a facing cue the names are all there is: keep their sides, face accordingly.
  if (!f.facing_found && (arms_named || legs_named)) {
    Slot l = arms_named ? Slot::leftUpperArm : Slot::leftUpperLeg;
    vec3 left = flatten(g.pos(m.node(l)) - g.pos(m.node(mirror(l))), f.up);
    if (glm::length(left) > 1e-6f) {
      f.left = glm::normalize(left);
      f.forward = glm::normalize(glm::cross(f.left, f.up));
      f.facing_from = "names";
    }
  }
  bool arms_swapped = put_on_anatomical_side(g, f, m, true);
  bool legs_swapped = put_on_anatomical_side(g, f, m, false);
  int named = int(arms_named) + int(legs_named);
  int mirrored = int(arms_named && arms_swapped) + int(legs_named && legs_swapped);
  m.names_mirrored = named > 0 && mirrored * 2 > named;
  m.up = f.up;
  m.forward = f.forward;

  // A body stands on its legs: feet below the pelvis, hands clear of the ground.
  const int hips = m.node(Slot::hips);
  float foot_level = 0.0f, leg_length = 0.0f;
  for (auto [t, ft] : {std::pair{Slot::leftUpperLeg, Slot::leftFoot}, std::pair{Slot::rightUpperLeg, Slot::rightFoot}}) {
    vec3 d = g.pos(m.node(ft)) - g.pos(hips);
    if (glm::length(d) < 1e-6f || glm::dot(glm::normalize(d), f.up) > -0.6f)
      return refuse(m, "legs do not hang below the pelvis (a four-legged or lying body)");
    foot_level += 0.5f * height_of(g, m.node(ft), f.up);
    leg_length += 0.5f * (height_of(g, m.node(t), f.up) - height_of(g, m.node(ft), f.up));
  }
  for (Slot h : {Slot::leftHand, Slot::rightHand})
    if (height_of(g, m.node(h), f.up) - foot_level < 0.25f * leg_length)
      return refuse(m, "the arms reach the ground like legs (a four-legged body)");
  m.pose = rest_pose(g, f, m);
  m.humanoid = true;
  return m;
}

// ---- classify_full's steps --------------------------------------------------------------------

// 1. A VRM humanoid map in the file, when it is complete and passes the same checks.
std::optional<HumanoidMap> vrm_map_that_stands(const RigGraph& g, const Skeleton& sk) {
  auto vrm = slots_from_vrm(sk);
  if (!vrm) return std::nullopt;
  vrm->strategy = "full";
  if (!missing_required(*vrm).empty()) return std::nullopt;
  HumanoidMap v = settle(g, *vrm, true, true);
  if (!v.humanoid) return std::nullopt;
  return v;
}

// 2a. The bone with a spine and two legs below it, tried with glTF's +Y up and with no up assumed
//     (a file that ignores the convention), the best of all (better_split).
std::optional<PelvisSplit> best_pelvis_split(const RigGraph& g) {
  std::optional<PelvisSplit> best;
  for (std::optional<vec3> up : {std::optional<vec3>(vec3(0, 1, 0)), std::optional<vec3>()}) {
    for (size_t i = 0; i < g.sk.nodes.size(); ++i)
      if (auto p = pelvis_split(g, static_cast<int>(i), up); p && (!best || better_split(*p, *best))) best = p;
  }
  return best;
}

// 2b. Hips is the split itself, or its parent when the legs hang from the first spine bone (3ds
//     Max Biped): a parent named pelvis, or one the thighs sit nearer to.
int hips_at_split(const RigGraph& g, const PelvisSplit& split) {
  const int n = split.node;
  if (g.names[n].part == BonePart::hips) return n;
  int p = g.sk.nodes[n].parent;
  if (p < 0 || !g.member[p] || !g.pickable[p] || g.kids[p].size() != 1) return n;
  bool legs_at_parent = true;
  for (int l : split.legs) legs_at_parent = legs_at_parent && g.dist(l, p) < 0.8f * g.dist(l, n);
  if (g.names[p].part == BonePart::hips || (legs_at_parent && g.names[n].part != BonePart::root)) return p;
  return n;
}

// 4. The bone of the spine branch with a head above it and two long side branches (the arms).
std::optional<ChestSplit> best_chest_split(const RigGraph& g, int spine_root, const vec3& up) {
  std::optional<ChestSplit> best;
  std::vector<int> spine_nodes = g.subtree(spine_root);
  spine_nodes.insert(spine_nodes.begin(), spine_root);
  for (int n : spine_nodes)
    if (auto c = chest_split(g, n, up); c && (!best || c->score > best->score * 1.0001f)) best = c;
  return best;
}

// 5. Spine and Chest slots at the ends of the path from the pelvis to the chest. When the arms
//    grow out of a bone named neck, that is the neck (`neck_at_chest`) and the chest the bone
//    below it. False when there is no bone between.
bool guess_spine_and_chest(const RigGraph& g, const PelvisSplit& split, int hips, int chest, HumanoidMap& m,
                           int& neck_at_chest) {
  std::vector<int> spine_path = pickable_only(g, g.path(split.spine, chest));
  if (hips != split.node) spine_path.insert(spine_path.begin(), split.node);
  if (spine_path.empty()) return false;
  neck_at_chest = -1;
  if (g.names[chest].part == BonePart::neck && spine_path.size() >= 2 && spine_path.back() == chest) {
    neck_at_chest = chest;
    spine_path.pop_back();
  }
  m.nodes[index(Slot::spine)] = spine_path.front();
  m.nodes[index(Slot::chest)] = spine_path.back();
  return true;
}

// 6. Neck and Head: the path to the highest bone above the chest; "head" by name, else from the
//    end (head_on_path), the neck the first bone of the path below it. False without a head.
bool guess_neck_and_head(const RigGraph& g, const ChestSplit& chest, const vec3& up, int neck_at_chest, HumanoidMap& m) {
  std::vector<int> cand = g.subtree(chest.head);
  cand.insert(cand.begin(), chest.head);
  int top = chest.head;
  for (int n : cand)
    if (height_of(g, n, up) > height_of(g, top, up)) top = n;
  std::vector<int> p = pickable_only(g, g.path(chest.head, top));
  if (p.empty()) return false;
  int h = find_named(g, p, 0, {BonePart::head});
  if (h < 0) h = head_on_path(g, chest.node, p);
  m.nodes[index(Slot::head)] = p[h];
  if (neck_at_chest >= 0) m.nodes[index(Slot::neck)] = neck_at_chest;
  else if (h >= 1) m.nodes[index(Slot::neck)] = p[0];
  return true;
}

// Which of two limbs the names put on the left (provisional: step 9 checks the anatomical
// sides), and whether the names say anything about it.
struct NamedSides {
  bool named = false;       // the two chains' names disagree, at least one says a side
  bool first_left = true;   // the first chain is the left one
};

NamedSides named_sides(const RigGraph& g, const std::vector<int>& chain0, const std::vector<int>& chain1) {
  NameSide side0 = chain_side(g, chain0), side1 = chain_side(g, chain1);
  return {side0 != side1 && (side0 != NameSide::none || side1 != NameSide::none),
          !(side0 == NameSide::right || side1 == NameSide::left)};
}

// 7. Arms from the hands back. True when their names say the sides.
bool guess_arms(const RigGraph& g, const ChestSplit& chest, HumanoidMap& m) {
  Arm arms[2] = {find_arm(g, chest.arms[0]), find_arm(g, chest.arms[1])};
  const NamedSides sides = named_sides(g, arms[0].chain, arms[1].chain);
  set_arm(m, arms[0], sides.first_left);
  set_arm(m, arms[1], !sides.first_left);
  return sides.named;
}

// 8. Legs from the feet back; a foot parented elsewhere is found where the leg ends (a bone no
//    slot or leg has taken). True when their names say the sides.
bool guess_legs(const RigGraph& g, const PelvisSplit& split, HumanoidMap& m) {
  const vec3 up_body = glm::normalize(g.pos(m.node(Slot::head)) - g.pos(split.node) + vec3(1e-9f));
  Leg legs[2] = {find_leg(g, split.legs[0], up_body), find_leg(g, split.legs[1], up_body)};
  for (auto& l : legs) {
    if (l.calf >= 0 && l.foot < 0) {
      std::vector<int> used(m.nodes.begin(), m.nodes.end());
      for (const auto& other : legs) used.insert(used.end(), other.chain.begin(), other.chain.end());
      l.foot = foot_from_end(g, l.thigh, l.calf, up_body, used);
      if (l.foot >= 0) {
        auto c = pickable_only(g, g.main_chain(l.foot));
        if (c.size() >= 2) l.toes = c[1];
      }
    }
  }
  const NamedSides sides = named_sides(g, legs[0].chain, legs[1].chain);
  set_leg(m, legs[0], sides.first_left);
  set_leg(m, legs[1], !sides.first_left);
  return sides.named;
}

// 11. Optional slots that were not found warn; the body stands without them.
void warn_missing_optional(HumanoidMap& m) {
  std::string absent;
  for (Slot s : {Slot::chest, Slot::neck, Slot::leftShoulder, Slot::rightShoulder, Slot::leftToes, Slot::rightToes})
    if (!m.has(s)) absent += (absent.empty() ? "" : ", ") + std::string(slot_name(s));
  for (Slot thumb : {Slot::leftThumb, Slot::rightThumb}) {
    bool any = false;
    for (size_t f = 0; f < 5; ++f) any = any || m.nodes[index(thumb) + f] >= 0;
    if (!any) absent += (absent.empty() ? "" : ", ") + std::string(thumb == Slot::leftThumb ? "left" : "right") + " fingers";
  }
  if (!absent.empty()) m.warnings.push_back("optional slots not found: " + absent);
}

}  // namespace

HumanoidMap classify_full(const Skeleton& sk) {
  HumanoidMap m;
  m.strategy = "full";
  if (sk.nodes.empty()) return refuse(m, "no nodes");
  RigGraph g(sk);

  // 1. A VRM humanoid map in the file: used when it is complete and passes the same checks.
  if (auto vrm = vrm_map_that_stands(g, sk)) return *vrm;
  if (std::none_of(g.member.begin(), g.member.end(), [](char c) { return c != 0; }))
    return refuse(m, "no rig: the file has no joints");

  // 2. Guess Hips: the bone with a spine and two legs below it (pelvis_split), legs that reach
  //    the ground first (a chest with long hanging arms has such a shape too), then the one
  //    whose shortest branch is longest; its parent when the legs hang from the first spine
  //    bone (hips_at_split).
  const std::optional<PelvisSplit> split = best_pelvis_split(g);
  if (!split || split->score < 0.1f * g.scale) return refuse(m, "no pelvis: no bone has a spine above it and two legs below it");
  const int hips = hips_at_split(g, *split);
  m.nodes[index(Slot::hips)] = hips;

  // 3. The spine branch and the two leg branches come with the split (split->spine, ->legs).

  // 4. Guess Chest: the bone of the spine branch with a head above it and two long side branches
  //    (the arms); from here on up is the way from the pelvis to the chest.
  const std::optional<ChestSplit> chest = best_chest_split(g, split->spine, split->up);
  if (!chest) return refuse(m, "no chest: no spine bone carries two arms and a head");
  const vec3 up_guess = glm::normalize(g.pos(chest->node) - g.pos(split->node) + split->up * 1e-3f * g.scale);

  // 5. Guess Spine and Chest slots along the path from the pelvis to the chest.
  int neck_at_chest = -1;
  if (!guess_spine_and_chest(g, *split, hips, chest->node, m, neck_at_chest))
    return refuse(m, "no spine between the pelvis and the chest");

  // 6. Guess Neck and Head: the path to the highest bone above the chest.
  if (!guess_neck_and_head(g, *chest, up_guess, neck_at_chest, m)) return refuse(m, "no head above the chest");

  // 7. Guess Arms from the hands back, 8. Legs from the feet back (sides provisional until 9).
  const bool arms_named = guess_arms(g, *chest, m);
  const bool legs_named = guess_legs(g, *split, m);

  // 9. Required slots, then geometry: up, facing, anatomical sides, standing body, pose.
  if (std::string missing = missing_required(m); !missing.empty())
    return refuse(m, "not a two-armed, two-legged, one-headed body: no " + missing);
  m = settle(g, m, arms_named, legs_named);
  if (!m.humanoid) return m;

  // 10. Guess Fingers on each hand (optional: a missing finger warns nothing, the body stands).
  find_fingers(g, m.node(Slot::leftHand), true, m);
  find_fingers(g, m.node(Slot::rightHand), false, m);

  // 11. Optional slots that were not found warn.
  warn_missing_optional(m);
  return m;
}

}  // namespace embody::detail
