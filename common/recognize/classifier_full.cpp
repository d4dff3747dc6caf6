// The `full` strategy: structure finds the body (pelvis, chest, limbs from their ends), names
// say which bone of a chain is which, geometry decides up, facing and the anatomical sides.
// classify_full, at the end, reads as numbered steps (Godot's auto-mapping style); each step is a
// named function above it. The shape tests they call (pelvis_split, chest_split, find_arm, ...)
// live in torso_splits.cpp, limbs.cpp and fingers.cpp (classifier_parts.hpp).
#include <algorithm>
#include <optional>

#include <embody/recognize/body_geometry.hpp>
#include <embody/recognize/classifier_parts.hpp>
#include <embody/recognize/evidence.hpp>

namespace embody::detail {
namespace {

// Where a bone sits in its limb chain, as evidence ("chain: bone 3 of 5 of the arm from the chest").
void note_chain(const RigGraph& g, HumanoidMap& m, Slot s, int n, const std::vector<int>& chain, const char* limb) {
  if (n < 0) return;
  auto at = std::find(chain.begin(), chain.end(), n);
  if (at == chain.end()) {
    chose(m, s, std::string("chain: found where the ") + limb + " chain ends (" + bone(g, n) + ")");
    return;
  }
  chose(m, s, "chain: bone " + std::to_string(at - chain.begin() + 1) + " of " + std::to_string(chain.size()) +
                  " of the " + limb + " from its root " + bone(g, chain.front()));
}

void set_arm(const RigGraph& g, HumanoidMap& m, const Arm& a, bool left) {
  const int side = left ? 0 : 1;
  const std::pair<Slot, int> slots[] = {{Slot::leftShoulder, a.shoulder}, {Slot::leftUpperArm, a.upper},
                                        {Slot::leftLowerArm, a.lower}, {Slot::leftHand, a.hand}};
  for (auto [s, n] : slots) {
    m.nodes[side_index(s, side)] = n;
    note_chain(g, m, side_slot(s, side), n, a.chain, "arm");
  }
  if (a.hand >= 0 && g.kids[a.hand].size() >= 2) chose(m, side_slot(Slot::leftHand, side), "geometry: the fingers fan out from it");
}

void set_leg(const RigGraph& g, HumanoidMap& m, const Leg& l, bool left) {
  const int side = left ? 0 : 1;
  const std::pair<Slot, int> slots[] = {{Slot::leftUpperLeg, l.thigh}, {Slot::leftLowerLeg, l.calf},
                                        {Slot::leftFoot, l.foot}, {Slot::leftToes, l.toes}};
  for (auto [s, n] : slots) {
    m.nodes[side_index(s, side)] = n;
    note_chain(g, m, side_slot(s, side), n, l.chain, "leg");
  }
  if (l.foot >= 0) chose(m, side_slot(Slot::leftFoot, side), "geometry: the leg's bone near the ground");
}

// `looked` says what was looked for and where it was not found (classify --explain).
HumanoidMap refuse(HumanoidMap m, std::string why, std::string looked = "") {
  m.humanoid = false;
  m.reason = std::move(why);
  if (!looked.empty()) looked_for(m, "refused: " + std::move(looked));
  m.nodes.fill(-1);
  m.evidence.fill(SlotEvidence{});
  return m;
}

// The facing votes and the side confidences into the map; a warning when strong cues disagree.
void record_sides(const RigGraph& g, const BodyFrame& f, HumanoidMap& m) {
  m.sides.facing_from = f.facing_from;
  m.sides.votes = f.votes;
  m.sides.confidence = f.confidence;
  m.sides.low_confidence = !f.disagreement.empty();
  m.sides.arms = f.confidence * side_clarity(g, f, m, true);
  m.sides.legs = f.confidence * side_clarity(g, f, m, false);
  if (m.sides.low_confidence)
    m.warnings.push_back("facing cues disagree (" + f.disagreement + "): the sides follow " + f.facing_from +
                         ", low confidence");
  for (size_t i = 0; i < kSlotCount; ++i)
    if (Slot s = slot_at(i); mirror(s) != s && m.nodes[i] >= 0)
      chose(m, s, "geometry: on the anatomical " + std::string(slot_name(s).rfind("left", 0) == 0 ? "left" : "right") +
                      " (facing from " + f.facing_from + ")");
}

// Geometry and sanity checks shared by the VRM path and the structural path: the frame, the
// anatomical sides, a body that stands on its legs, the required slots, the pose.
HumanoidMap settle(const RigGraph& g, HumanoidMap m, bool arms_named, bool legs_named) {
  // The thumbs are a facing cue: the fingers found on a copy (step 10 finds them for good).
  HumanoidMap with_fingers = m;
  find_fingers(g, finger_base(g, m, true), true, with_fingers);
  find_fingers(g, finger_base(g, m, false), false, with_fingers);
  BodyFrame f = body_frame(g, with_fingers);
  // Without a facing cue the names are all there is: keep their sides, face accordingly.
  if (!f.facing_found && (arms_named || legs_named)) {
    Slot l = arms_named ? Slot::leftUpperArm : Slot::leftUpperLeg;
    vec3 left = flatten(g.pos(m.node(l)) - g.pos(m.node(mirror(l))), f.up);
    if (glm::length(left) > 1e-6f) {
      f.left = glm::normalize(left);
      f.forward = glm::normalize(glm::cross(f.left, f.up));
      f.facing_from = "names";
      f.votes.push_back({"names", 1.0f, true});
      f.confidence = 0.5f;
    }
  }
  bool arms_swapped = put_on_anatomical_side(g, f, m, true);
  bool legs_swapped = put_on_anatomical_side(g, f, m, false);
  int named = int(arms_named) + int(legs_named);
  int mirrored = int(arms_named && arms_swapped) + int(legs_named && legs_swapped);
  m.names_mirrored = named > 0 && mirrored * 2 > named;
  m.up = f.up;
  m.forward = f.forward;
  record_sides(g, f, m);

  // A body stands on its legs: feet below the pelvis, hands clear of the ground. The two legs
  // are judged together: a stride kicks one foot far behind, but the pair still hangs down.
  const int hips = m.node(Slot::hips);
  float foot_level = 0.0f, leg_length = 0.0f, mean_down = 0.0f;
  for (auto [t, ft] : {std::pair{Slot::leftUpperLeg, Slot::leftFoot}, std::pair{Slot::rightUpperLeg, Slot::rightFoot}}) {
    vec3 d = g.pos(m.node(ft)) - g.pos(hips);
    float down = glm::length(d) < 1e-6f ? 0.0f : glm::dot(glm::normalize(d), f.up);
    mean_down += 0.5f * down;
    if (down > -0.25f)
      return refuse(m, "legs do not hang below the pelvis (a four-legged or lying body)",
                    "feet below the pelvis " + bone(g, hips) + ": the foot " + bone(g, m.node(ft)) + " is not");
    foot_level += 0.5f * height_of(g, m.node(ft), f.up);
    leg_length += 0.5f * (height_of(g, m.node(t), f.up) - height_of(g, m.node(ft), f.up));
  }
  if (mean_down > -0.6f)
    return refuse(m, "legs do not hang below the pelvis (a four-legged or lying body)",
                  "legs that hang down together below the pelvis " + bone(g, hips) + ": they reach out sideways");
  for (Slot h : {Slot::leftHand, Slot::rightHand}) {  // an arm without a hand bone ends at its forearm
    const int end = m.node(m.has(h) ? h : side_slot(Slot::leftLowerArm, h == Slot::rightHand));
    if (height_of(g, end, f.up) - foot_level < 0.25f * leg_length)
      return refuse(m, "the arms reach the ground like legs (a four-legged body)",
                    "hands clear of the ground: the arm's end " + bone(g, end) + " is near the feet' level");
  }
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
  for (size_t i = 0; i < kSlotCount; ++i)
    if (vrm->nodes[i] >= 0) chose(*vrm, slot_at(i), "name: the file's VRM humanoid map says so");
  HumanoidMap v = settle(g, *vrm, true, true);
  if (!v.humanoid) return std::nullopt;
  // Finger bones are optional in VRM and exporters leave them out (all of a hand's, or the
  // thumbs): found by structure under the map's own hands, the map's finger slots kept.
  find_fingers(g, v.node(Slot::leftHand), true, v);
  find_fingers(g, v.node(Slot::rightHand), false, v);
  weigh_evidence(g, v);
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
//     Max Biped): a parent named pelvis, or one the thighs sit nearer to; the spine's first bone
//     when the legs hang beside it from a floor-level root.
int hips_at_split(const RigGraph& g, const PelvisSplit& split) {
  const int n = split.node;
  if (split.hips_beside) return split.spine;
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
  if (hips == split.spine && !spine_path.empty()) spine_path.erase(spine_path.begin());
  else if (hips != split.node) spine_path.insert(spine_path.begin(), split.node);
  if (spine_path.empty()) return false;
  neck_at_chest = -1;
  if (g.names[chest].part == BonePart::neck && spine_path.size() >= 2 && spine_path.back() == chest) {
    neck_at_chest = chest;
    spine_path.pop_back();
  }
  m.nodes[index(Slot::spine)] = spine_path.front();
  m.nodes[index(Slot::chest)] = spine_path.back();
  chose(m, Slot::spine, "chain: the first bone on the path from the pelvis to the chest");
  chose(m, Slot::chest, neck_at_chest >= 0 ? "chain: the bone below the neck the arms grow out of"
                                            : "chain: the spine bone that carries both arms and the head");
  chose(m, Slot::chest, "geometry: two long side branches (the arms) and the head above");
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
  if (h < 0) {
    h = head_on_path(g, chest.node, p);
    chose(m, Slot::head, "geometry: the head's place on the path up to the highest bone " + bone(g, top));
  }
  m.nodes[index(Slot::head)] = p[h];
  chose(m, Slot::head, "chain: bone " + std::to_string(h + 1) + " of the path from the chest up");
  if (neck_at_chest >= 0) m.nodes[index(Slot::neck)] = neck_at_chest;
  else if (h >= 1) m.nodes[index(Slot::neck)] = p[0];
  if (m.has(Slot::neck)) chose(m, Slot::neck, "chain: the first bone between the chest and the head");
  else looked_for(m, "neck: no bone between the chest " + bone(g, chest.node) + " and the head " + bone(g, p[h]));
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
  set_arm(g, m, arms[0], sides.first_left);
  set_arm(g, m, arms[1], !sides.first_left);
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
  set_leg(g, m, legs[0], sides.first_left);
  set_leg(g, m, legs[1], !sides.first_left);
  return sides.named;
}

// 11. Optional slots that were not found warn; the body stands without them.
void warn_missing_optional(const RigGraph& g, HumanoidMap& m) {
  for (int side : {0, 1}) {
    const std::string sn = side == 0 ? "left" : "right";
    if (!m.has(side_slot(Slot::leftShoulder, side)))
      looked_for(m, sn + "Shoulder: no bone between the chest and the upper arm " + bone(g, m.node(side_slot(Slot::leftUpperArm, side))));
    if (!m.has(side_slot(Slot::leftToes, side)))
      looked_for(m, sn + "Toes: no bone after the foot " + bone(g, m.node(side_slot(Slot::leftFoot, side))) + " in the leg");
    if (!m.has(side_slot(Slot::leftThumb, side)) && !m.has(side_slot(Slot::leftIndex, side)))
      looked_for(m, sn + " fingers: fewer than two finger chains below the hand " + bone(g, m.node(side_slot(Slot::leftHand, side))));
    for (int f = 0; f < 5; ++f)
      if (Slot s = side_slot(slot_at(index(Slot::leftThumb) + f), side); m.has(s))
        chose(m, s, "chain: a finger chain of the hand " + bone(g, m.node(side_slot(Slot::leftHand, side))));
  }
  std::string absent;
  for (Slot s : {Slot::chest, Slot::neck, Slot::leftShoulder, Slot::rightShoulder, Slot::leftHand, Slot::rightHand,
                 Slot::leftToes, Slot::rightToes})
    if (!m.has(s)) absent += (absent.empty() ? "" : ", ") + std::string(slot_name(s));
  for (Slot thumb : {Slot::leftThumb, Slot::rightThumb}) {
    if (!m.has(thumb == Slot::leftThumb ? Slot::leftHand : Slot::rightHand)) continue;  // said above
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
  if (sk.nodes.empty()) return refuse(m, "no nodes", "nodes in the file: none");
  RigGraph g(sk);

  // 1. A VRM humanoid map in the file: used when it is complete and passes the same checks.
  if (auto vrm = vrm_map_that_stands(g, sk)) return *vrm;
  if (std::none_of(g.member.begin(), g.member.end(), [](char c) { return c != 0; }))
    return refuse(m, "no rig: the file has no joints", "skin joints (or bones of a mesh-less tree): none");

  // 2. Guess Hips: the bone with a spine and two legs below it (pelvis_split), legs that reach
  //    the ground first (a chest with long hanging arms has such a shape too), then the one
  //    whose shortest branch is longest; its parent when the legs hang from the first spine
  //    bone (hips_at_split).
  const std::optional<PelvisSplit> split = best_pelvis_split(g);
  if (!split || split->score < 0.1f * g.scale)
    return refuse(m, "no pelvis: no bone has a spine above it and two legs below it",
                  split ? "a pelvis with three branches a tenth of the body long; the best, " + bone(g, split->node) +
                              ", has one of " + std::to_string(split->score) + " m"
                        : "a pelvis: no joint has a branch up and two branches down");
  const int hips = hips_at_split(g, *split);
  m.nodes[index(Slot::hips)] = hips;
  chose(m, Slot::hips, hips == split->node ? "chain: the bone with a spine above it and two legs below it"
                                           : "chain: the parent of the split " + bone(g, split->node) + ", the legs hang at it");
  if (split->grounded) chose(m, Slot::hips, "geometry: both legs reach the ground");

  // 3. The spine branch and the two leg branches come with the split (split->spine, ->legs).

  // 4. Guess Chest: the bone of the spine branch with a head above it and two long side branches
  //    (the arms); from here on up is the way from the pelvis to the chest.
  const std::optional<ChestSplit> chest = best_chest_split(g, split->spine, split->up);
  if (!chest)
    return refuse(m, "no chest: no spine bone carries two arms and a head",
                  "a bone above the pelvis " + bone(g, hips) + " with a head above it and two long side branches");
  const vec3 up_guess = glm::normalize(g.pos(chest->node) - g.pos(split->node) + split->up * 1e-3f * g.scale);

  // 5. Guess Spine and Chest slots along the path from the pelvis to the chest.
  int neck_at_chest = -1;
  if (!guess_spine_and_chest(g, *split, hips, chest->node, m, neck_at_chest))
    return refuse(m, "no spine between the pelvis and the chest",
                  "a bone on the path from " + bone(g, hips) + " to the chest " + bone(g, chest->node));

  // 6. Guess Neck and Head: the path to the highest bone above the chest.
  if (!guess_neck_and_head(g, *chest, up_guess, neck_at_chest, m))
    return refuse(m, "no head above the chest", "a bone above the chest " + bone(g, chest->node));

  // 7. Guess Arms from the hands back, 8. Legs from the feet back (sides provisional until 9).
  const bool arms_named = guess_arms(g, *chest, m);
  const bool legs_named = guess_legs(g, *split, m);

  // 9. Required slots, then geometry: up, facing, anatomical sides, standing body, pose.
  if (std::string missing = missing_required(m); !missing.empty())
    return refuse(m, "not a two-armed, two-legged, one-headed body: no " + missing,
                  "arms from the hands back below the chest " + bone(g, chest->node) + " and legs from the feet back below " +
                      bone(g, split->node) + ": no " + missing);
  m = settle(g, m, arms_named, legs_named);
  if (!m.humanoid) return m;

  // 10. Guess Fingers on each hand (optional: a missing finger warns nothing, the body stands).
  find_fingers(g, finger_base(g, m, true), true, m);
  find_fingers(g, finger_base(g, m, false), false, m);

  // 11. Optional slots that were not found warn.
  warn_missing_optional(g, m);
  weigh_evidence(g, m);
  return m;
}

}  // namespace embody::detail
