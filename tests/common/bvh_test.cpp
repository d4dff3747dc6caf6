#include <embody/eval/bvh.hpp>

#include <gtest/gtest.h>

#include <random>

#include "test_paths.hpp"

namespace embody {
namespace {

const char* kClip =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "  JOINT Spine\n"
    "  {\n"
    "    OFFSET 0 10 0\n"
    "    CHANNELS 3 Xrotation Yrotation Zrotation\n"
    "    End Site\n"
    "    {\n"
    "      OFFSET 0 5 0\n"
    "    }\n"
    "  }\n"
    "  JOINT Leg\n"
    "  {\n"
    "    OFFSET 2 -10 0\n"
    "    CHANNELS 1 Zrotation\n"
    "  }\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.5\n"
    "1 2 3 0 0 0 0 0 0 0\n"
    "1 2 3 90 0 0 0 0 0 -90\n";

TEST(Bvh, ReadsHierarchyAndMotion) {
  BvhResult r = parse_bvh(kClip, 0.01f);
  ASSERT_TRUE(r.clip) << r.error;
  const BvhClip& c = *r.clip;
  ASSERT_EQ(c.joints.size(), 4u);
  EXPECT_EQ(c.joints[0].name, "Hips");
  EXPECT_EQ(c.joints[1].name, "Spine");
  EXPECT_EQ(c.joints[2].name, "Spine_End");
  EXPECT_TRUE(c.joints[2].end_site);
  EXPECT_EQ(c.joints[3].parent, 0);
  EXPECT_EQ(c.channel_count, 10u);
  EXPECT_EQ(c.frame_count, 2u);
  EXPECT_FLOAT_EQ(c.frame_time, 0.5f);
  EXPECT_NEAR(c.joints[1].offset.y, 0.1f, 1e-6f);  // units applied
  Skeleton sk = c.skeleton();
  ASSERT_EQ(sk.nodes.size(), 4u);
  EXPECT_EQ(sk.roots, std::vector<int>{0});
  EXPECT_NEAR(sk.nodes[2].world_position().y, 0.15f, 1e-6f);
  EXPECT_FALSE(sk.nodes[2].is_joint);
  EXPECT_NEAR(sk.height, 0.25f, 1e-6f);
  std::vector<vec3> p;
  std::vector<quat> q;
  c.world_pose(0, p, q);
  EXPECT_NEAR(glm::length(p[0] - vec3(0.01f, 0.02f, 0.03f)), 0.0f, 1e-6f);  // positions in metres
  c.world_pose(1, p, q);
  // Root Zrotation 90: the spine (0, 0.1, 0) turns to -X.
  EXPECT_NEAR(glm::length(p[1] - (p[0] + vec3(-0.1f, 0, 0))), 0.0f, 1e-5f);
  // The leg's own Z -90 composes after its parent's: the end stays at the leg joint's position.
  EXPECT_NEAR(glm::length(p[3] - (p[0] + vec3(0.1f, 0.02f, 0))), 0.0f, 1e-5f);
}

TEST(Bvh, ChannelOrderIsHonoured) {
  // ZYX vs XYZ order of the same two rotations give different results: R = Rz * Rx vs Rx * Rz.
  auto clip = [](const char* order, const char* values) {
    return std::string("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 ") + order +
           "\nJOINT B\n{\nOFFSET 0 1 0\nCHANNELS 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n" + values + "\n";
  };
  BvhResult zx = parse_bvh(clip("Zrotation Yrotation Xrotation", "90 0 90"), 1.0f);
  BvhResult xz = parse_bvh(clip("Xrotation Yrotation Zrotation", "90 0 90"), 1.0f);
  ASSERT_TRUE(zx.clip && xz.clip) << zx.error << xz.error;
  std::vector<vec3> a, b;
  zx.clip->world_positions(0, a);
  xz.clip->world_positions(0, b);
  // Rz(90) * Rx(90) * (0,1,0) = Rz(90) * (0,0,1) = (0,0,1); Rx(90) * Rz(90) * (0,1,0) = Rx(90) * (-1,0,0) = (-1,0,0).
  EXPECT_NEAR(glm::length(a[1] - vec3(0, 0, 1)), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::length(b[1] - vec3(-1, 0, 0)), 0.0f, 1e-5f);
}

TEST(Bvh, AcceptsCrlfAndTabs) {
  std::string s;
  for (const char* p = kClip; *p; ++p) {
    if (*p == '\n') s += "\r\n";
    else if (*p == ' ') s += '\t';
    else s += *p;
  }
  BvhResult r = parse_bvh(s, 1.0f);
  ASSERT_TRUE(r.clip) << r.error;
  EXPECT_EQ(r.clip->frame_count, 2u);
}

void expect_error(const std::string& text, const std::string& contains) {
  BvhResult r = parse_bvh(text, 1.0f);
  EXPECT_FALSE(r.clip) << "accepted: " << text;
  EXPECT_NE(r.error.find(contains), std::string::npos) << "error was: " << r.error;
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  size_t at = s.find(from);
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST(Bvh, DamagedInputFailsWithTheLine) {
  expect_error("", "line 1: empty file");
  expect_error("HELLO", "line 1: expected HIERARCHY");
  expect_error(replace(kClip, "OFFSET 0 10 0", "OFFSET 0 x 0"), "line 8: OFFSET of 'Spine' needs three numbers");
  expect_error(replace(kClip, "Xrotation Yrotation Zrotation", "Xrotation Wrotation Zrotation"), "line 9: unknown channel 'Wrotation'");
  expect_error(replace(kClip, "CHANNELS 1 Zrotation", "CHANNELS 9 Zrotation"), "line 18: CHANNELS needs a count");
  expect_error(replace(kClip, "1 2 3 90 0 0 0 0 0 -90", "1 2 3 90 0 0 0 0 0"), "line 25: frame 1 has 9 values, expected 10");
  expect_error(replace(kClip, "1 2 3 90 0 0 0 0 0 -90", "1 2 3 90 0 0 0 nan 0 -90"), "line 25: frame 1: 'nan' is not a finite number");
  expect_error(replace(kClip, "Frames: 2", "Frames: 3"), "file ends after 2 of 3 frames");
  expect_error(replace(kClip, "Frame Time: 0.5", "Frame Time: -1"), "line 23: 'Frame Time:' needs a positive");
  expect_error(replace(kClip, "}\nMOTION", "MOTION"), "line 20: MOTION inside joint 'Hips' (missing '}')");
  expect_error(replace(kClip, "JOINT Leg\n  {", "JOINT Leg\n  OFFSET"), "line 16: expected '{' after joint 'Leg'");
  expect_error(std::string(kClip).substr(0, std::string(kClip).find("JOINT Leg")), "file ends inside HIERARCHY");
  expect_error(std::string(kClip).substr(0, std::string(kClip).find("Site")), "line 10: expected 'Site' after End");
}

TEST(Bvh, NeverCrashesOnMutatedInput) {
  std::mt19937 rng(5);
  const std::string base = kClip;
  const char alphabet[] = "{}0123456789.-eE \n\r\tJOINTEndSiteCHANNELSXYZrotationposition";
  int accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    std::string s = base;
    int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      size_t at = rng() % s.size();
      switch (rng() % 4) {
        case 0: s[at] = alphabet[rng() % (sizeof alphabet - 1)]; break;
        case 1: s.erase(at, 1 + rng() % 8); break;
        case 2: s.insert(at, 1, alphabet[rng() % (sizeof alphabet - 1)]); break;
        case 3: s.resize(at); break;
      }
      if (s.empty()) s = "x";
    }
    BvhResult r = parse_bvh(s, 1.0f);
    if (r.clip) {
      ++accepted;
      // Whatever was accepted is consistent and can be played.
      ASSERT_EQ(r.clip->values.size(), r.clip->frame_count * r.clip->channel_count);
      std::vector<vec3> p;
      for (size_t f = 0; f < r.clip->frame_count; ++f) r.clip->world_positions(f, p);
      r.clip->skeleton();
    } else {
      ASSERT_EQ(r.error.rfind("line ", 0), 0u) << r.error;
    }
  }
  EXPECT_GT(accepted, 0);
}

TEST(Bvh, ReadsTheCorpusClips) {
  auto corpus = test::corpus_dir();
  if (!corpus) GTEST_SKIP() << test::corpus_missing_message();
  int clips = 0;
  for (const auto& e : std::filesystem::directory_iterator(*corpus / "motions")) {
    if (e.path().extension() != ".bvh") continue;
    BvhResult r = load_bvh(e.path().string());
    ASSERT_TRUE(r.clip) << r.error;
    EXPECT_EQ(r.clip->channel_count, 96u) << e.path();
    EXPECT_GT(r.clip->frame_count, 200u);
    Skeleton sk = r.clip->skeleton();
    // CMU: a person between 1.2 and 2.2 m tall once units are converted.
    EXPECT_GT(sk.height, 1.2f) << e.path();
    EXPECT_LT(sk.height, 2.2f) << e.path();
    ++clips;
  }
  EXPECT_GE(clips, 1);
}

}  // namespace
}  // namespace embody
