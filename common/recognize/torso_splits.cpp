// Where the torso parts: the pelvis (a spine and two legs below it) and the chest (a head and two
// arms above it), and the head on the way up from the chest.
#include <algorithm>
#include <cmath>
#include <tuple>

#include <embody/recognize/classifier_parts.hpp>

namespace embody::detail {
namespace {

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

// How a leg hangs from `hang` along `along`: its end's direction and its lowest point (end points
// outside the rig count: a leg bone's tail node marks where it ends).
struct LegDrop {
  float along = 0.0f;  // dot of the direction hang -> the main chain's end with `along`
  float low = 0.0f;
  bool grounded = false;  // set by the caller, who knows the body's extent
};

LegDrop leg_drop(const RigGraph& g, int hang, int leg, const vec3& along) {
  LegDrop d;
  vec3 dir = glm::normalize(g.pos(g.main_chain(leg).back()) - g.pos(hang) + vec3(1e-12f));
  d.along = glm::dot(dir, along);
  d.low = height_of(g, leg, along);
  for (int n : g.sk.descendants(leg))
    if (!g.cut[n]) d.low = std::min(d.low, height_of(g, n, along));
  return d;
}

}  // namespace

// Whether `n` is where a spine and two legs part: it carries most of the body (a hand whose
// fingers branch far from the wrist has three long branches too, but few bones), the spine is the
// branch with the most bones (arms and head included; a spine name wins), the legs the two
// longest others (leg names win); along `up` (nullopt: the way the spine starts) both legs drop
// (their ends below, or on the ground) and the spine rises.
std::optional<PelvisSplit> pelvis_split(const RigGraph& g, int n, const std::optional<vec3>& up, int via) {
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
  // Legs hang from where they start: beside the spine's first bone when both thighs sit far nearer
  // it than `n` (a floor-level root carrying the pelvis and, as its siblings, the thighs).
  p.hips_beside = true;
  for (int i = 0; i < 2; ++i) p.hips_beside = p.hips_beside && g.dist(legs[i], p.spine) < 0.5f * g.dist(legs[i], n);
  const int hang = p.hips_beside ? p.spine : n;
  const float here = height_of(g, hang, along);
  float spine_top = height_of(g, p.spine, along);
  for (int d : g.sk.descendants(p.spine))
    if (!g.cut[d]) spine_top = std::max(spine_top, height_of(g, d, along));
  LegDrop drop[2];
  for (int i = 0; i < 2; ++i) {
    p.legs[i] = legs[i];
    drop[i] = leg_drop(g, hang, legs[i], along);
    drop[i].grounded = drop[i].low - body_low <= 0.05f * (body_high - body_low);
  }
  const bool both_grounded = drop[0].grounded && drop[1].grounded;
  for (int i = 0; i < 2; ++i) {
    // A leg in a stride leans away from straight down, but its foot still touches the ground; a
    // foot kicked far behind does neither, while the other leg stands and the pair hangs down.
    const LegDrop& other = drop[1 - i];
    bool down = drop[i].along < -0.3f;
    bool pair_down = other.along < -0.3f && other.grounded && drop[i].along + other.along < -0.6f;
    // The spine rises at least a third as far as the legs drop (a chest with hanging arms has
    // only a short neck and head above it); a fifth when both legs stand on the ground (hanging
    // arms do not reach it; stylised long legs under a short torso do).
    bool rises = spine_top - here >= (both_grounded ? 0.2f : 0.35f) * (here - drop[i].low);
    bool drops = here - drop[i].low >= 0.08f * (body_high - body_low);
    if ((!down && !drop[i].grounded && !pair_down) || !rises || !drops) return std::nullopt;
    p.down -= 0.5f * drop[i].along;
  }
  p.grounded = both_grounded;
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

namespace {

// Whether, with `head` taken for the head branch at `n`, the two longest other branches are a
// pair of arms of similar length. An arm raised above the head (an animation frame kept as the
// rest pose) rises higher than the head, but taking it for the head leaves the other arm and the
// short neck as the "pair". (The head branch itself may be long: chibi heads outreach the arms.)
bool leaves_an_arm_pair(const RigGraph& g, int n, int head) {
  std::vector<float> others;
  for (int k : g.kids_by_reach(n))
    if (k != head) others.push_back(g.branch_reach(n, k));
  return others.size() >= 2 && others[1] >= 0.7f * others[0];
}

}  // namespace

// Whether `n` is where the arms and the head part: the head is the branch that rises highest (a
// neck/head name wins) among those that leave a pair of arms (all of them when none does), the
// arms the two longest others (arm names with sides win, and named arms outscore a longer unnamed
// pair such as hair or a cape).
std::optional<ChestSplit> chest_split(const RigGraph& g, int n, const vec3& up) {
  if (g.kids[n].size() < 3) return std::nullopt;
  ChestSplit c;
  c.node = n;
  std::tuple<bool, bool, float> best{false, false, -1e30f};  // named, leaves arms, rises highest
  for (int k : g.kids[n]) {
    float top = height_of(g, k, up);
    for (int d : g.subtree(k)) top = std::max(top, height_of(g, d, up));
    std::tuple<bool, bool, float> key{named_in_branch(g, k, {BonePart::neck, BonePart::head}, 2) > 0,
                                      leaves_an_arm_pair(g, n, k), top};
    if (c.head < 0 || key > best) best = key, c.head = k;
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

}  // namespace embody::detail
