// The finger rig (common/ik/finger_rig.hpp) posed the way the web client poses it, on synthetic rigs
// and every corpus humanoid: a fist brings the fingertips into the palm, a point leaves the index
// where it was, IWER's pinch (tests/data/hand_curls_pinch.json, what the web client sends for it)
// brings the thumb tip to the index tip. The palm here is the anatomy's, from the thumb's side.
#include <embody/ik/finger_rig.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <embody/recognize/classifier.hpp>
#include "classifier_corpus.hpp"
#include "ik_test_rigs.hpp"
#include "synthetic_rig.hpp"
#include "test_paths.hpp"

namespace embody {
namespace {

// ---- posing ------------------------------------------------------------------------------------

// Every node's world matrix with the given local rotations in place of the rest ones.
std::vector<mat4> posed_world(const Skeleton& sk, const std::vector<FingerRotation>& turns) {
  std::vector<Transform> local(sk.nodes.size());
  for (size_t i = 0; i < sk.nodes.size(); ++i) local[i] = sk.nodes[i].rest;
  std::vector<bool> turned(sk.nodes.size(), false);
  for (const FingerRotation& t : turns) local[t.node].rotation = t.local, turned[t.node] = true;
  std::vector<mat4> world(sk.nodes.size());
  std::vector<bool> done(sk.nodes.size(), false);
  std::function<const mat4&(int)> at = [&](int n) -> const mat4& {
    if (!done[n]) {
      const mat4 own = turned[n] ? local[n].matrix() : sk.nodes[n].rest_local;
      world[n] = sk.nodes[n].parent >= 0 ? at(sk.nodes[n].parent) * own : own;
      done[n] = true;
    }
    return world[n];
  };
  for (size_t i = 0; i < sk.nodes.size(); ++i) at(static_cast<int>(i));
  return world;
}

vec3 rest_pos(const Skeleton& sk, int n) { return sk.nodes[n].world_position(); }

// Where a finger's tip is, in its last joint's frame: the next node down the chain (the farthest
// child), else the last segment carried on half its length.
vec3 tip_in_last(const Skeleton& sk, const FingerChain& c, const vec3& hand) {
  const int last = c.joints.back().node;
  vec3 tip;
  float far = -1.0f;
  for (int ch : sk.nodes[last].children)
    if (float d = glm::length(rest_pos(sk, ch) - rest_pos(sk, last)); d > far) far = d, tip = rest_pos(sk, ch);
  if (far <= 0.0f) {
    const vec3 before = c.joints.size() > 1 ? rest_pos(sk, c.joints[c.joints.size() - 2].node) : hand;
    tip = rest_pos(sk, last) + 0.5f * (rest_pos(sk, last) - before);
  }
  return transform_point(glm::inverse(sk.nodes[last].rest_world), tip);
}

// ---- one hand ----------------------------------------------------------------------------------

struct HandCheck {
  const Skeleton& sk;
  const FingerRig& rig;
  int side;
  vec3 hand;                       // wrist (the hand node, else the knuckles' mean)
  vec3 centre;                     // the palm's centre: the wrist and the four knuckles
  vec3 palm{0.0f};                 // the palm's facing, 0 without a thumb to tell it
  float size = 0.0f;               // wrist to the farthest rest fingertip
  const FingerChain* chain[kFingerCount] = {};

  // Per finger, its tip (or with `outer`: the mean of its joints past the base and its tip).
  std::vector<vec3> tips(const HandCurls& curls, bool outer_mean = false) const {
    std::vector<FingerRotation> turns;
    pose_fingers(rig, sk, side, curls, turns);
    const auto world = posed_world(sk, turns);
    std::vector<vec3> out(kFingerCount, vec3(0.0f));
    for (int f = 0; f < kFingerCount; ++f) {
      if (!chain[f]) continue;
      out[f] = transform_point(world[chain[f]->joints.back().node], tip_in_last(sk, *chain[f], hand));
      if (!outer_mean) continue;
      for (size_t j = 1; j < chain[f]->joints.size(); ++j) out[f] += vec3(world[chain[f]->joints[j].node][3]);
      out[f] /= static_cast<float>(chain[f]->joints.size());
    }
    return out;
  }
  std::vector<vec3> outer(const HandCurls& curls) const { return tips(curls, true); }
};

HandCheck make_check(const Skeleton& sk, const HumanoidMap& map, const FingerRig& rig, int side) {
  HandCheck h{sk, rig, side, vec3(0.0f), vec3(0.0f)};
  for (const FingerChain& c : rig.sides[side]) h.chain[c.finger] = &c;
  vec3 knuckles(0.0f);
  int n = 0;
  for (const FingerChain& c : rig.sides[side]) knuckles += rest_pos(sk, c.joints[0].node), ++n;
  knuckles /= static_cast<float>(std::max(n, 1));
  const int hand = map.node(side_slot(Slot::leftHand, side));
  h.hand = hand >= 0 ? rest_pos(sk, hand) : knuckles;
  vec3 sum = h.hand;
  int count = 1;
  for (int f = 1; f < kFingerCount; ++f)
    if (h.chain[f]) sum += rest_pos(sk, h.chain[f]->joints[0].node), ++count;
  h.centre = sum / static_cast<float>(count);
  const auto rest = h.tips(HandCurls{});
  for (int f = 0; f < kFingerCount; ++f)
    if (h.chain[f]) h.size = std::max(h.size, glm::length(rest[f] - h.hand));
  // The anatomy: a left palm faces fingers x thumb, a right one thumb x fingers.
  if (h.chain[0] && count > 1) {
    const vec3 along = glm::normalize(h.centre - h.hand);
    vec3 thumb = rest_pos(sk, h.chain[0]->joints[0].node) + rest[0] - 2.0f * h.centre;
    thumb -= along * glm::dot(thumb, along);
    if (glm::length(thumb) > 0.02f * h.size) {
      thumb = glm::normalize(thumb);
      h.palm = glm::normalize(side == 0 ? glm::cross(along, thumb) : glm::cross(thumb, along));
    }
  }
  return h;
}

HandCurls all(uint8_t base, uint8_t tip) {
  HandCurls h{};
  for (auto& f : h) f = {base, tip, 0};
  return h;
}

HandCurls from_fixture(const char* key) {
  std::ifstream in(test::source_dir() / "tests" / "data" / "hand_curls_pinch.json");
  const auto j = nlohmann::json::parse(in);
  HandCurls h{};
  for (int f = 0; f < kFingerCount; ++f)
    h[f] = {j[key][f][0].get<uint8_t>(), j[key][f][1].get<uint8_t>(), j[key][f][2].get<int8_t>()};
  return h;
}

// What the checks measured over a set of hands (shares of the hand's size).
struct Figures {
  std::vector<float> fist_gain, pinch_gap, relaxed_gap, point_drift;
  std::vector<std::string> rows;   // one per hand
  std::string row;
  void note(const char* fmt, float v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, fmt, v);
    row += buf;
  }
  void print(const char* what) const {
    auto show = [](const char* name, std::vector<float> v) {
      if (v.empty()) return;
      std::sort(v.begin(), v.end());
      std::printf("    %s: n=%zu min %.3f median %.3f max %.3f\n", name, v.size(), v.front(), v[v.size() / 2], v.back());
    };
    std::printf("[%s] (shares of the hand's length)\n", what);
    show("fist: fingertip closer to the palm centre by", fist_gain);
    show("pinch: thumb tip to index tip", pinch_gap);
    show("relaxed: thumb tip to index tip", relaxed_gap);
    show("point: index tip moved", point_drift);
    if (std::getenv("EMBODY_FINGER_ROWS"))
      for (const auto& r : rows) std::printf("    %s\n", r.c_str());
    std::fflush(stdout);
  }
};

// A fist brings every fingertip nearer the palm's centre (0.15 of the hand for a three-joint
// finger, 0.1 for a little finger, 0.08 for a shorter chain: its knuckle alone bends) and the index, middle and ring fingers
// onto the palm's side (when the thumb tells which side that is): the mean of the outer joints and
// tip moves there by 0.03 of the hand (a fully curled finger's tip alone comes back near the
// knuckle's plane; three right angles put the mean a tenth in). The little finger sits on the
// palm's edge, where its side is least clear (one corpus rig grips at rest: 0.00 there), and the
// thumb's fist goes past the pinch, across the palm: both are only measured. "At rest" is curl 0.
void check_fist(const HandCheck& h, Figures& fig) {
  const auto rest = h.tips(HandCurls{});
  const auto fist = h.tips(all(255, 255));
  const auto rest_outer = h.outer(HandCurls{}), fist_outer = h.outer(all(255, 255));
  for (int f = 0; f < kFingerCount; ++f) {
    if (!h.chain[f]) continue;
    SCOPED_TRACE("finger " + std::to_string(f));
    const float gain = (glm::length(rest[f] - h.centre) - glm::length(fist[f] - h.centre)) / h.size;
    fig.note(" fist%.2f", gain);
    if (f == 0) continue;
    fig.fist_gain.push_back(gain);
    EXPECT_GT(gain, h.chain[f]->joints.size() < 3 ? 0.08f : f == 4 ? 0.1f : 0.15f);
    if (glm::length(h.palm) == 0.0f) continue;
    const float palmward = glm::dot(fist_outer[f] - rest_outer[f], h.palm) / h.size;
    fig.note("/%.2f", palmward);
    if (f < 4) {
      EXPECT_GT(palmward, 0.03f) << "the finger curled toward the back of the hand";
    }
  }
}

// A point: the index stays put, the other fingers curl.
void check_point(const HandCheck& h, Figures& fig) {
  if (!h.chain[1]) return;
  HandCurls point = all(255, 255);
  point[1] = {0, 0, 0};
  const auto rest = h.tips(HandCurls{});
  const auto pointing = h.tips(point);
  const float drift = glm::length(pointing[1] - rest[1]) / h.size;
  fig.point_drift.push_back(drift);
  EXPECT_LT(drift, 1e-3f);
  for (int f = 2; f < kFingerCount; ++f) {
    if (h.chain[f]) {
      EXPECT_GT(glm::length(pointing[f] - rest[f]), 0.2f * h.size) << "finger " << f;
    }
  }
}

// IWER's pinch brings the thumb tip to the index tip: within kPinchGap of the hand's length and
// at most kPinchShare of the gap in IWER's relaxed hand. The thumb is aimed at the index's pinch
// but reaches as far as the avatar's thumb is long: over the corpus the gap is 0.04..0.55 of the
// hand, median 0.12 (the population test below holds the median to 0.15).
constexpr float kPinchGap = 0.6f, kPinchShare = 0.6f;
void check_pinch(const HandCheck& h, Figures& fig) {
  if (!h.chain[0] || !h.chain[1]) return;
  const auto pinch = h.tips(from_fixture("pinch"));
  const auto relaxed = h.tips(from_fixture("relaxed"));
  const float gap = glm::length(pinch[0] - pinch[1]) / h.size;
  const float open = glm::length(relaxed[0] - relaxed[1]) / h.size;
  fig.pinch_gap.push_back(gap);
  fig.relaxed_gap.push_back(open);
  fig.note(" pinch %.3f", gap);
  fig.note(" open %.3f", open);
  EXPECT_LT(gap, kPinchGap);
  EXPECT_LT(gap, kPinchShare * open);
}

void check_hands(const Skeleton& sk, const HumanoidMap& map, Figures& fig, const std::string& what) {
  const FingerRig rig = build_finger_rig(sk, map);
  for (int side = 0; side < 2; ++side) {
    SCOPED_TRACE(what + (side == 0 ? " left" : " right"));
    if (rig.sides[side].empty()) continue;
    const HandCheck h = make_check(sk, map, rig, side);
    ASSERT_GT(h.size, 0.0f);
    fig.row = what + (side == 0 ? " L" : " R");
    for (const auto& c : rig.sides[side]) fig.note(" %.0f", static_cast<float>(c.joints.size()));
    check_fist(h, fig);
    check_point(h, fig);
    check_pinch(h, fig);
    fig.rows.push_back(fig.row);
  }
}

// ---- the tests ---------------------------------------------------------------------------------

TEST(FingerRig, SyntheticRigsCurlTheirPalmsDown) {
  Figures fig;
  for (int v = 0; v < 7; ++v) {
    test::RigOptions o;
    o.a_pose = v == 1;
    o.bone_roll = v == 2;
    o.mirrored = v == 3;
    o.z_up = v == 4;
    o.centimetres = v == 5;
    o.size = v == 6 ? 0.6f : 1.0f;
    const auto r = test::make_test_rig(o);
    check_hands(r.skeleton, r.map, fig, "variant " + std::to_string(v));
    // These palms face down (a T pose) or down and in (an A pose): a fist's fingertips go there.
    const FingerRig rig = build_finger_rig(r.skeleton, r.map);
    for (int side = 0; side < 2; ++side) {
      const HandCheck h = make_check(r.skeleton, r.map, rig, side);
      const auto rest = h.tips(HandCurls{}), fist = h.tips(all(255, 255));
      const vec3 palm = o.a_pose ? glm::normalize(vec3(side == 0 ? -1 : 1, -1, 0)) : vec3(0, -1, 0);
      for (int f = 1; f < 3; ++f)
        EXPECT_GT(glm::dot(fist[f] - rest[f], palm), 0.3f * h.size) << "variant " << v << " side " << side << " finger " << f;
    }
  }
  const Skeleton daz = test::genesis_like(test::kDaz);
  const HumanoidMap map = classify(daz);
  ASSERT_TRUE(map.humanoid);
  check_hands(daz, map, fig, "genesis-like");
  fig.print("FingerRig synthetic");
}

TEST(FingerRig, EveryFingerHasItsChainAndUnitAxes) {
  const Skeleton daz = test::genesis_like(test::kDaz);
  const FingerRig rig = build_finger_rig(daz, classify(daz));
  for (int side = 0; side < 2; ++side) {
    ASSERT_EQ(rig.sides[side].size(), 5u);
    for (const FingerChain& c : rig.sides[side]) {
      ASSERT_FALSE(c.joints.empty());
      EXPECT_LE(c.joints.size(), static_cast<size_t>(kFingerJointsMax));
      EXPECT_NEAR(glm::length(c.joints[0].curl_axis), 1.0f, 1e-4f);
      EXPECT_NEAR(glm::length(c.joints[0].spread_axis), 1.0f, 1e-4f);
      EXPECT_GT(c.joints[0].max_curl, 0.0f);
    }
  }
  // No hands, no fingers: nothing to pose.
  test::RigOptions o;
  o.no_hands = true;
  const auto r = test::make_test_rig(o);
  EXPECT_TRUE(build_finger_rig(r.skeleton, r.map).empty());
}

TEST(FingerRig, SpreadTurnsAwayFromTheMiddleFinger) {
  const Skeleton daz = test::genesis_like(test::kDaz);
  const HumanoidMap map = classify(daz);
  const FingerRig rig = build_finger_rig(daz, map);
  for (int side = 0; side < 2; ++side) {
    const HandCheck h = make_check(daz, map, rig, side);
    HandCurls spread{};
    for (auto& f : spread) f.spread = 127;
    const auto rest = h.tips(HandCurls{}), spread_tips = h.tips(spread);
    const vec3 middle = rest_pos(daz, h.chain[2]->joints[0].node);
    for (int f : {1, 3, 4}) {
      const vec3 base = rest_pos(daz, h.chain[f]->joints[0].node);
      const vec3 away = glm::normalize(base - middle);
      EXPECT_GT(glm::dot(spread_tips[f] - rest[f], away), 0.005f) << "side " << side << " finger " << f;
    }
    const vec3 thumb_side = glm::normalize(rest_pos(daz, h.chain[1]->joints[0].node) - middle);
    EXPECT_GT(glm::dot(spread_tips[2] - rest[2], thumb_side), 0.005f) << "the middle finger turns toward the thumb";
  }
}

// The avatars the project ships (the browser tests wear them).
TEST(FingerRig, DefaultAvatarsFistPointAndPinch) {
  const auto dir = test::source_dir() / "assets" / "avatars";
  Figures fig;
  for (const auto& file : test::avatar_files(dir)) {
    const Skeleton sk = load_skeleton(file.string());
    const HumanoidMap map = classify(sk);
    ASSERT_TRUE(map.humanoid) << file;
    // Every hand with fingers gets a rig: the mannequins' all do; the bundled knight has mittens.
    const bool fingered = map.has(Slot::rightIndex) || map.has(Slot::rightThumb);
    if (file.stem().string().rfind("embody_", 0) == 0) EXPECT_TRUE(fingered) << file;
    EXPECT_EQ(!build_finger_rig(sk, map).sides[1].empty(), fingered) << file;
    check_hands(sk, map, fig, file.filename().string());
  }
  fig.print("FingerRig default avatars");
}

TEST(FingerRigCorpus, FistPointAndPinchReadOnEveryHumanoid) {
  if (!test::corpus_dir()) GTEST_SKIP() << test::corpus_missing_message();
  Figures fig;
  int hands = 0;
  for (const auto& a : test::corpus_avatars()) {
    const HumanoidMap map = classify(a.skeleton);
    if (!map.humanoid) continue;
    const FingerRig rig = build_finger_rig(a.skeleton, map);
    hands += !rig.sides[0].empty() + !rig.sides[1].empty();
    check_hands(a.skeleton, map, fig, a.path.filename().string());
  }
  EXPECT_GT(hands, 10);
  fig.print("FingerRig corpus");
  ASSERT_FALSE(fig.pinch_gap.empty());
  std::vector<float> gaps = fig.pinch_gap;
  std::sort(gaps.begin(), gaps.end());
  EXPECT_LT(gaps[gaps.size() / 2], 0.15f) << "the median pinch leaves the thumb off the index";
}

}  // namespace
}  // namespace embody
