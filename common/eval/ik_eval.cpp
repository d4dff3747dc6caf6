#include <embody/eval/ik_eval.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include <embody/eval/joint_limits.hpp>
#include <embody/ik/apply_output.hpp>
#include <embody/ik/rig.hpp>

namespace embody {

namespace {

struct Stat {
  double sum = 0;
  size_t n = 0;
  void add(double v) {
    sum += v;
    ++n;
  }
  double mean() const { return n ? sum / n : 0.0; }
};

double angle_deg(const quat& a, const quat& b) {
  float d = std::abs(glm::dot(glm::normalize(a), glm::normalize(b)));
  return 2.0 * std::acos(std::min(1.0f, d)) * 180.0 / 3.14159265358979;
}

// Mean |third difference| / dt^3 over joints and frames of a positions[frame][joint] series.
double jitter_of(const std::vector<std::vector<vec3>>& p, const std::vector<int>& joints, double dt) {
  Stat s;
  for (size_t f = 3; f < p.size(); ++f)
    for (int j : joints) s.add(glm::length(p[f][j] - 3.0f * p[f - 1][j] + 3.0f * p[f - 2][j] - p[f - 3][j]));
  return s.mean() / (dt * dt * dt);
}

// A hand at distance `d` from its shoulder can be reached: between the folded and the stretched arm.
bool within_reach(float d, float a, float b) { return d <= (a + b) * 0.999f && d >= std::abs(a - b) * 1.001f; }

// The clip's joints (end sites excluded), split at the spine: the upper body is what hangs below
// the spine, the lower body the rest (hips, legs).
struct JointSets {
  std::vector<int> all, upper, lower;
};

JointSets joint_sets(const BvhClip& clip, const Skeleton& skeleton, const IkRig& rig) {
  JointSets s;
  for (size_t j = 0; j < clip.joints.size(); ++j)
    if (!clip.joints[j].end_site) s.all.push_back(static_cast<int>(j));
  const int spine = rig.node(Slot::spine);
  for (int j : s.all) (skeleton.is_ancestor(spine, j) ? s.upper : s.lower).push_back(j);
  return s;
}

// The clip's world positions and rotations, per frame and joint.
struct ClipPoses {
  std::vector<std::vector<vec3>> p;
  std::vector<std::vector<quat>> r;
};

ClipPoses clip_poses(const BvhClip& clip) {
  ClipPoses c;
  c.p.resize(clip.frame_count);
  c.r.resize(clip.frame_count);
  for (size_t f = 0; f < clip.frame_count; ++f) clip.world_pose(f, c.p[f], c.r[f]);
  return c;
}

// A leading frame that jumps faster than a human moves (a synthetic rest pose at frame 0) is
// dropped: the first frame worth evaluating.
size_t first_natural_frame(const BvhClip& clip, const ClipPoses& cp, const std::vector<int>& joints) {
  const double dt = clip.frame_time;
  size_t first = 0;
  while (first + 4 < clip.frame_count) {
    float jump = 0;
    for (int j : joints) jump = std::max(jump, glm::length(cp.p[first + 1][j] - cp.p[first][j]));
    if (jump / dt <= 10.0) break;
    ++first;
  }
  return first;
}

// Where the solver plants ankles: a low percentile of the lower ankle per frame minus the rig's
// rest ankle height (the clip's own ground is not in the file).
float clip_floor(const BvhClip& clip, const IkRig& rig, const ClipPoses& cp, size_t first) {
  std::vector<float> lows;
  const int foot_node[2] = {rig.node(Slot::leftFoot), rig.node(Slot::rightFoot)};
  const float ankle = std::min(rig.rest_position(Slot::leftFoot).y, rig.rest_position(Slot::rightFoot).y) - rig.floor_height();
  for (size_t f = first; f < clip.frame_count; ++f) lows.push_back(std::min(cp.p[f][foot_node[0]].y, cp.p[f][foot_node[1]].y) - ankle);
  std::sort(lows.begin(), lows.end());
  return lows[lows.size() / 20];
}

// The headset and controller poses trackers rigidly attached to the clip's head and wrists would
// report, the clip lowered onto the floor.
TrackingFrame trackers_at(const IkRig& rig, const ClipPoses& cp, size_t f, const vec3& up_shift) {
  const int head = rig.node(Slot::head), hand[2] = {rig.node(Slot::leftHand), rig.node(Slot::rightHand)};
  TrackingFrame tf;
  tf.head = headset_from_head(rig, cp.p[f][head] - up_shift, cp.r[f][head], 1.0f);
  tf.left = controller_from_hand(rig, 0, cp.p[f][hand[0]] - up_shift, cp.r[f][hand[0]]);
  tf.right = controller_from_hand(rig, 1, cp.p[f][hand[1]] - up_shift, cp.r[f][hand[1]]);
  return tf;
}

// One JSON line: the solved position of every joint at frame `f`.
std::string dump_line(const BvhClip& clip, size_t f, const std::vector<int>& joints, const std::vector<vec3>& pos) {
  std::string line = "{\"frame\": " + std::to_string(f) + ", \"solved\": {";
  bool comma = false;
  char buf[128];
  for (int j : joints) {
    std::string name;  // JSON-escaped
    for (char c : clip.joints[j].name) {
      if (c == '"' || c == '\\') name.push_back('\\');
      name.push_back(c);
    }
    const vec3 q = pos[j];
    std::snprintf(buf, sizeof buf, "[%.5f, %.5f, %.5f]", q.x, q.y, q.z);
    line += std::string(comma ? ", " : "") + "\"" + name + "\": " + buf;
    comma = true;
  }
  return line + "}}\n";
}

// Errors of the solve on the clip's own skeleton, summed over frames.
struct ClipScores {
  Stat all, upper, lower, hands, hands_reach, rot;
  double hands_reach_max = 0;
  size_t hand_frames = 0, reach_frames = 0;
  std::vector<Stat> per_joint;
  std::vector<glm::dvec3> per_joint_bias;  // signed, in the clip's heading frame
};

// Errors of the retargeted solve on the avatar.
struct AvatarScores {
  Stat hand, reach, head;
  size_t hand_frames = 0, reach_frames = 0, within_1cm = 0;
  double hand_max = 0, reach_max = 0, head_max = 0;
  double stretch_min = 1e9, stretch_max = 0;
  size_t violations = 0;
  double worst_bend = 0;
  double drift = 0;  // the largest relative bone length change
};

// Solves the clip frame by frame, on its own skeleton and on the avatar, and keeps the scores.
class Evaluation {
 public:
  Evaluation(const BvhClip& clip, const Skeleton& skeleton, const IkRig& rig, const IkEvalOptions& options)
      : clip_(clip), skeleton_(skeleton), rig_(rig), options_(options), joints_(joint_sets(clip, skeleton, rig)),
        cp_(clip_poses(clip)), dt_(clip.frame_time) {
    // 1. The first natural frame; 2. the floor.
    first_ = first_natural_frame(clip, cp_, joints_.all);
    floor_ = clip_floor(clip, rig, cp_, first_);
    up_shift_ = vec3(0.0f, floor_, 0.0f);
    cal_ = client_calibration(rig);
    scores_.per_joint.resize(clip.joints.size());
    scores_.per_joint_bias.assign(clip.joints.size(), glm::dvec3(0.0));
  }
  size_t first() const { return first_; }
  float floor() const { return floor_; }

  // 3. Each frame: the trackers from the clip, the solve (timed), its errors, the avatar's.
  void run(const IkRig* avatar_rig) {
    for (size_t f = first_; f < clip_.frame_count; ++f) {
      const TrackingFrame tf = trackers_at(rig_, cp_, f, up_shift_);
      const float step = f == first_ ? 0.0f : static_cast<float>(dt_);
      std::vector<vec3> pos = solve_on_clip(tf, step);
      score_joints(f, pos);
      score_hands(f, pos);
      if (options_.dump) *options_.dump << dump_line(clip_, f, joints_.all, pos);
      sp_.push_back(std::move(pos));
      cpe_.push_back(cp_.p[f]);
      if (avatar_rig) solve_on_avatar(*avatar_rig, tf, step);
    }
  }

  // 4. Means and the series' measures (velocity error, jitter, solve time).
  void summarise(IkEvalResult& r) {
    r.frames = sp_.size();
    for (int j : joints_.all) {
      r.per_joint_cm.emplace_back(clip_.joints[j].name, scores_.per_joint[j].mean());
      r.per_joint_bias_cm.push_back(vec3(scores_.per_joint_bias[j] / double(std::max<size_t>(1, scores_.per_joint[j].n))));
    }
    r.mpjpe_cm = scores_.all.mean();
    r.upper_cm = scores_.upper.mean();
    r.lower_cm = scores_.lower.mean();
    r.hands_cm = scores_.hands.mean();
    r.hands_reachable_cm = scores_.hands_reach.mean();
    r.hands_reachable_max_cm = scores_.hands_reach_max;
    r.reachable_fraction = scores_.hand_frames ? double(scores_.reach_frames) / scores_.hand_frames : 0.0;
    r.mpjre_deg = scores_.rot.mean();
    r.mpjve_cms = velocity_error();
    r.jitter = jitter_of(sp_, joints_.all, dt_);
    r.clip_jitter = jitter_of(cpe_, joints_.all, dt_);
    r.jitter_ratio = r.clip_jitter > 0 ? r.jitter / r.clip_jitter : 0.0;
    r.foot_skate_cms = foot_skate(sp_);
    r.clip_foot_skate_cms = foot_skate(cpe_);
    summarise_times(r);
    r.calibration = cal_;
    r.stretch_max = stretch_max_;
    if (r.avatar) summarise_avatar(r);
  }

 private:
  // The solved joint positions on the clip's skeleton (raised back by the floor).
  std::vector<vec3> solve_on_clip(const TrackingFrame& tf, float step) {
    auto t0 = std::chrono::steady_clock::now();
    solve(rig_, options_.solver, cal_, tf, state_, step, out_);
    auto t1 = std::chrono::steady_clock::now();
    times_.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    stretch_max_ = std::max<double>(stretch_max_, std::max(out_.arm_stretch[0], out_.arm_stretch[1]));
    apply_ik_output(skeleton_, rig_, out_, world_);
    std::vector<vec3> pos(clip_.joints.size());
    for (size_t j = 0; j < pos.size(); ++j) pos[j] = vec3(world_[j][3]) + up_shift_;
    return pos;
  }

  // Position and rotation errors per joint; the signed position error in the clip's heading
  // frame (right from the left hip joint to the right one, forward = up x right).
  void score_joints(size_t f, const std::vector<vec3>& pos) {
    vec3 right = cp_.p[f][rig_.node(Slot::rightUpperLeg)] - cp_.p[f][rig_.node(Slot::leftUpperLeg)];
    right.y = 0.0f;
    right = glm::length(right) > 1e-6f ? glm::normalize(right) : vec3(1, 0, 0);
    const vec3 forward = glm::cross(vec3(0, 1, 0), right);
    for (int j : joints_.all) {
      const vec3 d = pos[j] - cp_.p[f][j];
      double e = glm::length(d) * 100.0;
      scores_.all.add(e);
      scores_.per_joint[j].add(e);
      scores_.per_joint_bias[j] += glm::dvec3(glm::dot(d, right), d.y, glm::dot(d, forward)) * 100.0;
      scores_.rot.add(angle_deg(decompose(world_[j]).rotation, cp_.r[f][j]));
    }
    for (int j : joints_.upper) scores_.upper.add(glm::length(pos[j] - cp_.p[f][j]) * 100.0);
    for (int j : joints_.lower) scores_.lower.add(glm::length(pos[j] - cp_.p[f][j]) * 100.0);
  }

  // Hand errors, overall and where the clip's hand was within reach of the solved shoulder.
  void score_hands(size_t f, const std::vector<vec3>& pos) {
    for (int side = 0; side < 2; ++side) {
      const int hand = rig_.node(side_slot(Slot::leftHand, side)), ua = rig_.node(side_slot(Slot::leftUpperArm, side));
      double e = glm::length(pos[hand] - cp_.p[f][hand]) * 100.0;
      scores_.hands.add(e);
      ++scores_.hand_frames;
      const float d = glm::length(cp_.p[f][hand] - pos[ua]);
      if (within_reach(d, rig_.upper_arm_length(side), rig_.forearm_length(side))) {
        scores_.hands_reach.add(e);
        scores_.hands_reach_max = std::max(scores_.hands_reach_max, e);
        ++scores_.reach_frames;
      }
    }
  }

  // The same trackers on the avatar (through the same calibration): its hands and eyes against
  // them, its elbows and knees against their limits, its bones against their rest length.
  void solve_on_avatar(const IkRig& ar, const TrackingFrame& tf, float step) {
    solve(ar, options_.solver, cal_, tf, avatar_state_, step, avatar_out_);
    apply_ik_output(*options_.avatar, ar, avatar_out_, avatar_world_);
    score_avatar_hands(ar, tf);
    const int head = ar.node(Slot::head);
    const TrackedPose eyes = headset_from_head(ar, vec3(avatar_world_[head][3]), decompose(avatar_world_[head]).rotation,
                                               avatar_out_.scale);
    const double he = glm::length(eyes.position - tf.head.position) * 100.0;
    avatar_.head.add(he);
    avatar_.head_max = std::max(avatar_.head_max, he);
    score_avatar_limits(ar);
    score_avatar_drift(ar);
  }

  // Each wrist against its controller; the share within 1 cm; the stretch the arm took.
  void score_avatar_hands(const IkRig& ar, const TrackingFrame& tf) {
    const float scale = avatar_out_.scale;
    for (int side = 0; side < 2; ++side) {
      const TrackedPose& target = side == 0 ? tf.left : tf.right;
      const float stretch = avatar_out_.arm_stretch[side];
      vec3 hand = wrist_position(ar, avatar_world_, side, stretch);  // an avatar may lack hand bones
      vec3 shoulder = vec3(avatar_world_[ar.node(side_slot(Slot::leftUpperArm, side))][3]);
      double e = glm::length(hand - target.position) * 100.0;
      avatar_.hand.add(e);
      avatar_.hand_max = std::max(avatar_.hand_max, e);
      if (e <= 1.0) ++avatar_.within_1cm;
      ++avatar_.hand_frames;
      avatar_.stretch_min = std::min<double>(avatar_.stretch_min, stretch);
      avatar_.stretch_max = std::max<double>(avatar_.stretch_max, stretch);
      const float d = glm::length(target.position - shoulder);
      if (within_reach(d, ar.upper_arm_length(side) * scale * stretch, ar.forearm_length(side) * scale * stretch)) {
        avatar_.reach.add(e);
        avatar_.reach_max = std::max(avatar_.reach_max, e);
        ++avatar_.reach_frames;
      }
    }
  }

  // A frame with an elbow or knee bent the wrong way past the tolerance is one violation.
  void score_avatar_limits(const IkRig& ar) {
    double worst = 0.0;
    for (int side = 0; side < 2; ++side) {
      worst = std::min<double>(worst, elbow_bend_deg(*options_.avatar, ar, avatar_world_, side, avatar_out_.arm_stretch[side]));
      worst = std::min<double>(worst, knee_bend_deg(*options_.avatar, ar, avatar_world_, side));
    }
    if (worst < -kJointLimitToleranceDeg) ++avatar_.violations;
    avatar_.worst_bend = std::min(avatar_.worst_bend, worst);
  }

  // Bones keep their rest length (at the avatar's scale; a stretched arm's bones by its stretch).
  void score_avatar_drift(const IkRig& ar) {
    const float scale = avatar_out_.scale;
    for (size_t s = 1; s < kBodySlotCount; ++s) {
      int ps = ar.parent_slot(slot_at(s));
      if (!ar.has(slot_at(s)) || ps < 0) continue;
      float rest = glm::length(ar.rest_position(slot_at(s)) - ar.rest_position(slot_at(ps))) * scale;
      if (rest < 1e-6f) continue;
      const Slot sl = slot_at(s);
      rest *= slot_length_factor(sl, avatar_out_);
      float now = glm::length(vec3(avatar_world_[ar.node(sl)][3]) - vec3(avatar_world_[ar.node(slot_at(ps))][3]));
      avatar_.drift = std::max(avatar_.drift, std::abs(static_cast<double>(now / rest) - 1.0));
    }
  }

  void summarise_avatar(IkEvalResult& r) const {
    r.avatar_hand_cm = avatar_.hand.mean();
    r.avatar_hand_max_cm = avatar_.hand_max;
    r.avatar_hand_reachable_cm = avatar_.reach.mean();
    r.avatar_hand_reachable_max_cm = avatar_.reach_max;
    r.avatar_reachable_fraction = avatar_.hand_frames ? double(avatar_.reach_frames) / avatar_.hand_frames : 0.0;
    r.avatar_hand_within_1cm = avatar_.hand_frames ? double(avatar_.within_1cm) / avatar_.hand_frames : 0.0;
    r.avatar_head_cm = avatar_.head.mean();
    r.avatar_head_max_cm = avatar_.head_max;
    r.avatar_stretch_min = avatar_.stretch_min;
    r.avatar_stretch_max = avatar_.stretch_max;
    r.avatar_arm_fit[0] = avatar_state_.hands[0].arm_fit;
    r.avatar_arm_fit[1] = avatar_state_.hands[1].arm_fit;
    r.avatar_limit_violations = avatar_.violations;
    r.avatar_worst_bend_deg = avatar_.worst_bend;
    r.avatar_bone_drift = avatar_.drift;
  }

  // Mean horizontal ankle speed while the ankle is on the ground (within 2 cm of the rig's
  // standing ankle height above the floor), cm/s, over a positions[frame][joint] series.
  double foot_skate(const std::vector<std::vector<vec3>>& p) const {
    Stat skate;
    for (int side = 0; side < 2; ++side) {
      const int foot = rig_.node(side_slot(Slot::leftFoot, side));
      const float ground = floor_ + rig_.rest_position(side_slot(Slot::leftFoot, side)).y - rig_.floor_height() + 0.02f;
      for (size_t f = 1; f < p.size(); ++f) {
        if (p[f][foot].y > ground || p[f - 1][foot].y > ground) continue;
        vec3 d = p[f][foot] - p[f - 1][foot];
        d.y = 0.0f;
        skate.add(glm::length(d) / dt_ * 100.0);
      }
    }
    return skate.mean();
  }

  // Mean joint velocity error, cm/s.
  double velocity_error() const {
    Stat vel;
    for (size_t f = 1; f < sp_.size(); ++f)
      for (int j : joints_.all)
        vel.add(glm::length((sp_[f][j] - sp_[f - 1][j]) - (cpe_[f][j] - cpe_[f - 1][j])) / dt_ * 100.0);
    return vel.mean();
  }

  void summarise_times(IkEvalResult& r) {
    double sum = 0;
    for (double t : times_) sum += t;
    r.solve_us_mean = sum / times_.size();
    std::nth_element(times_.begin(), times_.begin() + times_.size() / 2, times_.end());
    r.solve_us_median = times_[times_.size() / 2];
  }

  const BvhClip& clip_;
  const Skeleton& skeleton_;
  const IkRig& rig_;
  const IkEvalOptions& options_;
  const JointSets joints_;
  const ClipPoses cp_;
  const double dt_;
  size_t first_ = 0;
  float floor_ = 0.0f;
  vec3 up_shift_{0.0f};
  Calibration cal_;
  IkState state_, avatar_state_;
  IkOutput out_, avatar_out_;
  std::vector<mat4> world_, avatar_world_;
  std::vector<std::vector<vec3>> sp_;   // solved positions per evaluated frame
  std::vector<std::vector<vec3>> cpe_;  // the clip's, the same frames
  std::vector<double> times_;           // solve times, microseconds
  double stretch_max_ = 1.0;
  ClipScores scores_;
  AvatarScores avatar_;
};

}  // namespace

bool meets_avatar_targets(const IkEvalResult& r) {
  return r.avatar && r.avatar_hand_within_1cm >= 0.99 && r.avatar_head_max_cm <= 1.0 && r.avatar_limit_violations == 0 &&
         r.avatar_stretch_min >= kArmStretchMin && r.avatar_stretch_max <= kArmStretchMax;
}

Calibration client_calibration(const IkRig& user) {
  Calibration c;
  c.height = user.eye_height() / kEyeHeightRatio;
  const float shoulders = glm::length(user.rest_position(Slot::leftUpperArm) - user.rest_position(Slot::rightUpperArm));
  float arms = 0.0f;
  for (int side = 0; side < 2; ++side) arms += user.upper_arm_length(side) + user.forearm_length(side);
  c.arm_span = shoulders + arms + 2.0f * kHandLengthRatio * c.height;
  return c;
}

IkEvalResult evaluate_ik(const BvhClip& clip, const Skeleton& skeleton, const HumanoidMap& map,
                         const IkEvalOptions& options) {
  IkEvalResult r;
  IkRig rig(skeleton, map);
  if (!rig.valid()) {
    r.error = "the clip's skeleton: " + rig.error();
    return r;
  }
  if (clip.frame_count < 4) {
    r.error = "clip has fewer than 4 frames";
    return r;
  }
  Evaluation eval(clip, skeleton, rig, options);
  r.skipped = eval.first();
  r.floor = eval.floor();
  std::unique_ptr<IkRig> avatar_rig;
  if (options.avatar && options.avatar_map) {
    avatar_rig = std::make_unique<IkRig>(*options.avatar, *options.avatar_map);
    if (!avatar_rig->valid()) {
      r.error = "the avatar: " + avatar_rig->error();
      return r;
    }
    r.avatar = true;
  }
  eval.run(avatar_rig.get());
  eval.summarise(r);
  r.ok = true;
  return r;
}

}  // namespace embody
