#include "motion.hpp"

#include <algorithm>
#include <cmath>

#include <embody/eval/bvh.hpp>
#include <embody/recognize/classifier.hpp>
#include <embody/ik/rig.hpp>
#include <embody/ik/solver.hpp>

namespace embody::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

protocol::Quat to_wire(const quat& q) { return {q.x, q.y, q.z, q.w}; }
protocol::Vec3 to_wire(const vec3& v) { return {v.x, v.y, v.z}; }

// A stable per-user fraction in [0, 1) (golden-ratio sequence): phases and clip offsets.
double user_fraction(size_t user) {
  const double g = 0.6180339887498949;
  double f = std::fmod(0.5 + g * static_cast<double>(user), 1.0);
  return f;
}

// 1. Synthetic: the head sways (yaw +-15 degrees at 0.3 Hz, a 2 cm bob at 1 Hz) above the user's
//    place; each hand draws a 10 cm circle in front of the chest at 0.5 Hz, the two in opposite
//    phase; the triggers follow the circles.
class SyntheticMotion final : public MotionSource {
 public:
  void sample(double t, size_t user, protocol::PoseFrame& out) const override {
    const double phase = 2 * kPi * user_fraction(user);
    const protocol::Vec3 base = user_placement(user);
    const float yaw = static_cast<float>(0.26 * std::sin(2 * kPi * 0.3 * t + phase));
    const float bob = static_cast<float>(0.02 * std::sin(2 * kPi * 1.0 * t + phase));
    out.flags = protocol::pose_head_valid | protocol::pose_left_valid | protocol::pose_right_valid;
    out.head.position = {base.x, 1.60f + bob, base.z};
    out.head.rotation = {0.0f, std::sin(yaw / 2), 0.0f, std::cos(yaw / 2)};
    for (int side = 0; side < 2; ++side) {
      const double a = 2 * kPi * 0.5 * t + phase + side * kPi;
      const float sx = side == 0 ? -1.0f : 1.0f;
      protocol::DevicePose& hand = side == 0 ? out.left : out.right;
      hand.position = {base.x + sx * 0.22f + 0.1f * static_cast<float>(std::cos(a)),
                       1.20f + 0.1f * static_cast<float>(std::sin(a)), base.z - 0.35f};
      hand.rotation = {0.0f, 0.0f, 0.0f, 1.0f};
    }
    const auto trigger = [&](int side) {
      return static_cast<uint8_t>(127.5 + 127.5 * std::sin(2 * kPi * 0.5 * t + phase + side * kPi));
    };
    out.buttons = {0, trigger(0), 0, trigger(1)};
  }
  std::string describe() const override { return "synthetic"; }
};

// 2. A BVH clip: the trackers a headset and two controllers rigidly attached to the clip's head
//    and wrists would report (the solver's own conventions, as embody-avatar ik-eval does), the
//    floor at y = 0 and the clip's start moved over the user's place. Precomputed per frame.
class BvhMotion final : public MotionSource {
 public:
  std::string init(const std::string& path) {
    BvhResult r = load_bvh(path);
    if (!r.clip) return path + ": " + r.error;
    const BvhClip& clip = *r.clip;
    if (clip.frame_count < 4) return path + ": fewer than 4 frames";
    Skeleton skeleton = clip.skeleton();
    HumanoidMap map = classify(skeleton);
    IkRig rig(skeleton, map);
    if (!rig.valid()) return path + ": not a humanoid clip: " + rig.error();
    const int head = rig.node(Slot::head);
    const int hand[2] = {rig.node(Slot::leftHand), rig.node(Slot::rightHand)};
    std::vector<std::vector<vec3>> pos(clip.frame_count);
    std::vector<std::vector<quat>> rot(clip.frame_count);
    for (size_t f = 0; f < clip.frame_count; ++f) clip.world_pose(f, pos[f], rot[f]);
    // A leading frame that jumps faster than a person moves (cgspeed's synthetic T-pose) is cut.
    size_t first = 0;
    while (first + 4 < clip.frame_count) {
      float jump = 0;
      for (size_t j = 0; j < pos[first].size(); ++j)
        jump = std::max(jump, glm::length(pos[first + 1][j] - pos[first][j]));
      if (jump / clip.frame_time <= 10.0f) break;
      ++first;
    }
    std::vector<float> lows;
    for (size_t f = first; f < clip.frame_count; ++f) {
      float lo = 1e30f;
      for (const vec3& p : pos[f]) lo = std::min(lo, p.y);
      lows.push_back(lo);
    }
    std::sort(lows.begin(), lows.end());
    const vec3 shift(pos[first][head].x, lows[lows.size() / 20], pos[first][head].z);
    for (size_t f = first; f < clip.frame_count; ++f) {
      Frame fr;
      TrackedPose h = headset_from_head(rig, pos[f][head] - shift, rot[f][head], 1.0f);
      TrackedPose l = controller_from_hand(rig, 0, pos[f][hand[0]] - shift, rot[f][hand[0]]);
      TrackedPose rr = controller_from_hand(rig, 1, pos[f][hand[1]] - shift, rot[f][hand[1]]);
      fr.head = {to_wire(h.position), to_wire(glm::normalize(h.rotation))};
      fr.left = {to_wire(l.position), to_wire(glm::normalize(l.rotation))};
      fr.right = {to_wire(rr.position), to_wire(glm::normalize(rr.rotation))};
      frames_.push_back(fr);
    }
    frame_time_ = clip.frame_time > 0 ? clip.frame_time : 1.0 / 120.0;
    name_ = path;
    return {};
  }

  void sample(double t, size_t user, protocol::PoseFrame& out) const override {
    const size_t n = frames_.size();
    const size_t offset = static_cast<size_t>(user_fraction(user) * static_cast<double>(n));
    const size_t f = (offset + static_cast<size_t>(t / frame_time_)) % n;
    const Frame& fr = frames_[f];
    const protocol::Vec3 base = user_placement(user);
    auto place = [&](protocol::DevicePose p) {
      p.position.x += base.x;
      p.position.z += base.z;
      return p;
    };
    out.flags = protocol::pose_head_valid | protocol::pose_left_valid | protocol::pose_right_valid;
    out.head = place(fr.head);
    out.left = place(fr.left);
    out.right = place(fr.right);
    out.buttons = {};
  }
  std::string describe() const override {
    return name_ + " (" + std::to_string(frames_.size()) + " frames)";
  }

 private:
  struct Frame {
    protocol::DevicePose head, left, right;
  };
  std::vector<Frame> frames_;
  double frame_time_ = 1.0 / 120.0;
  std::string name_;
};

}  // namespace

protocol::HandsBlock sim_hands(double t, size_t user) {
  protocol::HandsBlock h;
  h.flags = protocol::hand_left_tracked | protocol::hand_right_tracked;
  const double phase = 2 * kPi * (0.7 * t + user_fraction(user));
  auto hand = [&](protocol::HandCurls& curls, double offset) {
    for (size_t i = 0; i < curls.size(); ++i) {
      const double c = 0.5 + 0.5 * std::sin(phase + offset + 0.6 * static_cast<double>(i));
      curls[i].base = static_cast<uint8_t>(std::lround(255 * c));
      curls[i].tip = static_cast<uint8_t>(std::lround(200 * c));
      curls[i].spread = static_cast<int8_t>(std::lround(60 * std::cos(phase + offset)));
    }
  };
  hand(h.left, 0.0);
  hand(h.right, kPi);
  return h;
}

protocol::Vec3 user_placement(size_t user) {
  const size_t cell = user % 25;
  return {static_cast<float>(cell % 5) - 2.0f, 0.0f, static_cast<float>(cell / 5) - 2.0f};
}

std::unique_ptr<MotionSource> make_motion(const std::string& spec, std::string& error) {
  if (spec == "synthetic") return std::make_unique<SyntheticMotion>();
  auto m = std::make_unique<BvhMotion>();
  error = m->init(spec);
  if (!error.empty()) return nullptr;
  return m;
}

}  // namespace embody::sim
