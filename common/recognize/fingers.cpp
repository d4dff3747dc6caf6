// Finger chains of a hand, assigned to thumb..little: names, then Biped-style numbers, then geometry.
#include <algorithm>
#include <array>

#include <embody/recognize/classifier_parts.hpp>

namespace embody::detail {
namespace {


std::vector<int> pickable_kids(const RigGraph& g, int n) {
  std::vector<int> out;
  for (int k : g.kids[n])
    if (g.pickable[k]) out.push_back(k);
  return out;
}


bool names_finger_kind(const RigGraph& g, int n) {
  return g.names[n].part >= BonePart::thumb && g.names[n].part <= BonePart::little;
}

// A palm bone that carries several fingers (DAZ lCarpal1 with the index and middle, Rigify
// palm.01 with the index and thumb): no finger names it and two or more of its kids start chains.
// Its kids are the chains' roots in its place.
std::vector<int> spread_palms(const RigGraph& g, const std::vector<int>& roots) {
  std::vector<int> out;
  for (int r : roots) {
    std::vector<int> ks = pickable_kids(g, r);
    bool palm = !names_finger_kind(g, r) && ks.size() >= 2 &&
                std::all_of(ks.begin(), ks.end(), [&](int k) { return !pickable_kids(g, k).empty(); });
    if (palm) out.insert(out.end(), ks.begin(), ks.end());
    else out.push_back(r);
  }
  return out;
}

// A finger chain that hangs from the forearm beside the hand (a thumb parented to the forearm to
// turn with it): it starts near the hand (nearer than half the forearm), is a plain chain of two
// bones or more, and is shorter than the forearm; a twist helper beside the hand is one bone.
bool thumb_beside_hand(const RigGraph& g, int forearm, int hand, int k) {
  const float forearm_length = g.dist(forearm, hand);
  std::vector<int> c = pickable_only(g, g.main_chain(k));
  if (c.size() < 2 || g.dist(k, hand) >= 0.5f * forearm_length || g.reach[k] >= forearm_length) return false;
  return std::all_of(c.begin(), c.end(), [&](int n) { return pickable_kids(g, n).size() <= 1; });
}

// Where the fingers fan out: the hand, a generic palm bone below it ("FingerBase"), or the
// forearm when the hand is one of several palm bones hanging from it. The chains' roots there.
std::vector<int> finger_roots(const RigGraph& g, int hand) {
  std::vector<int> roots = pickable_kids(g, hand);
  while (roots.size() == 1 && !names_finger_kind(g, roots[0]) && pickable_kids(g, roots[0]).size() >= 2)
    roots = pickable_kids(g, roots[0]);
  int parent = g.sk.nodes[hand].parent;
  if (roots.size() < 2) {
    if (parent >= 0 && g.member[parent] && pickable_kids(g, parent).size() >= 3) roots = pickable_kids(g, parent);
  } else if (roots.size() < 5 && parent >= 0 && g.member[parent]) {
    for (int k : pickable_kids(g, parent))
      if (k != hand && thumb_beside_hand(g, parent, hand, k)) roots.push_back(k);
  }
  return spread_palms(g, roots);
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

// Whether a held slot's bone lies on the chain from `root` (the root or one of its bones below).
bool holds_chain(const RigGraph& g, const FingerSlots& held, int root) {
  for (int h : held)
    if (h >= 0 && (h == root || g.sk.is_ancestor(root, h))) return true;
  return false;
}

// Whether the first bone of a finger chain is its metacarpal: a name says so, or, when no name
// calls it a finger, the shape of a hand: it starts at the wrist (nearer to the hand than its own
// length), is longer than the bone after it, and three phalanges follow (UE5's index_metacarpal_l,
// a Rigify palm.01 with its names erased).
bool is_metacarpal(const RigGraph& g, int hand, int n) {
  if (g.names[n].metacarpal) return true;
  if (g.names[n].part >= BonePart::thumb && g.names[n].part <= BonePart::finger) return false;
  std::vector<int> c = pickable_only(g, g.main_chain(n));
  std::vector<int> ks = pickable_kids(g, n);
  if (c.size() < 4 || ks.size() != 1 || c[1] != ks[0]) return false;
  float first = g.dist(c[0], c[1]);
  return first > g.dist(hand, n) && first > g.dist(c[1], c[2]);
}

// LABELING.md: a finger's slot is its proximal bone, the metacarpal's kid; only the thumb keeps
// its metacarpal.
void past_metacarpals(const RigGraph& g, int hand, const FingerSlots& held, FingerSlots& slot) {
  for (int i = 1; i < 5; ++i) {
    if (slot[i] < 0 || slot[i] == held[i] || !is_metacarpal(g, hand, slot[i])) continue;
    std::vector<int> ks = pickable_kids(g, slot[i]);
    if (ks.size() == 1) slot[i] = ks[0];
  }
}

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

}  // namespace

// Where a hand's fingers start from: the hand, else the forearm of an arm without a hand bone
// when two or more chains hang from it (low-poly rigs, the palm in the forearm's mesh).
int finger_base(const RigGraph& g, const HumanoidMap& m, bool left) {
  if (int hand = m.node(left ? Slot::leftHand : Slot::rightHand); hand >= 0) return hand;
  const int forearm = m.node(left ? Slot::leftLowerArm : Slot::rightLowerArm);
  return forearm >= 0 && pickable_kids(g, forearm).size() >= 2 ? forearm : -1;
}

// Finger chains of one hand, assigned to thumb..little: names first (thumb, index, ...), then a
// Biped-style number (Finger0..4), then geometry (the thumb stands apart, the others in a row).
// Slots `m` already holds (a VRM map's) stay, and their chains are not assigned again.
void find_fingers(const RigGraph& g, int hand, bool left, HumanoidMap& m) {
  if (hand < 0) return;  // an arm that ends at the forearm, no fingers on it
  const std::vector<int> roots = finger_roots(g, hand);
  const Slot base = left ? Slot::leftThumb : Slot::rightThumb;
  if (roots.size() == 1) {  // one chain: a finger only when its name says which (a mitten is none)
    int first = roots[0];
    int k = finger_kind(g, first);
    if (k >= 0 && m.nodes[index(base) + k] < 0) m.nodes[index(base) + k] = first;
    return;
  }
  if (roots.empty()) return;
  FingerSlots held{-1, -1, -1, -1, -1};
  for (int i = 0; i < 5; ++i) held[i] = m.nodes[index(base) + i];
  FingerSlots slot = held;
  std::vector<int> rest;  // chains no name assigns
  for (int r : roots) {
    if (holds_chain(g, held, r)) continue;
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
  past_metacarpals(g, hand, held, slot);
  for (int i = 0; i < 5; ++i) m.nodes[index(base) + i] = slot[i];
}

}  // namespace embody::detail
