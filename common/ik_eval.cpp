#include "ik_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include "ik_apply.hpp"
#include "ik_rig.hpp"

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

}  // namespace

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
  const size_t nj = clip.joints.size();
  std::vector<int> joints, upper, lower;
  for (size_t j = 0; j < nj; ++j)
    if (!clip.joints[j].end_site) joints.push_back(static_cast<int>(j));
  const int spine = rig.node(Slot::spine);
  for (int j : joints) (skeleton.is_ancestor(spine, j) ? upper : lower).push_back(j);
  const int hand_node[2] = {rig.node(Slot::leftHand), rig.node(Slot::rightHand)};
  const int head_node = rig.node(Slot::head);

  // 1. The clip's world poses; a leading frame that jumps faster than a human moves (a synthetic
  //    rest pose at frame 0) is dropped.
  std::vector<std::vector<vec3>> cp(clip.frame_count);
  std::vector<std::vector<quat>> cr(clip.frame_count);
  for (size_t f = 0; f < clip.frame_count; ++f) clip.world_pose(f, cp[f], cr[f]);
  const double dt = clip.frame_time;
  size_t first = 0;
  while (first + 4 < clip.frame_count) {
    float jump = 0;
    for (int j : joints) jump = std::max(jump, glm::length(cp[first + 1][j] - cp[first][j]));
    if (jump / dt <= 10.0) break;
    ++first;
  }
  r.skipped = first;
  // 2. The floor: where the solver plants ankles, i.e. a low percentile of the lower ankle per
  //    frame minus the rig's rest ankle height (the clip's own ground is not in the file).
  std::vector<float> lows;
  const int foot_node[2] = {rig.node(Slot::leftFoot), rig.node(Slot::rightFoot)};
  const float ankle = std::min(rig.rest_position(Slot::leftFoot).y, rig.rest_position(Slot::rightFoot).y) - rig.floor_height();
  for (size_t f = first; f < clip.frame_count; ++f) lows.push_back(std::min(cp[f][foot_node[0]].y, cp[f][foot_node[1]].y) - ankle);
  std::sort(lows.begin(), lows.end());
  const float floor = lows[lows.size() / 20];
  r.floor = floor;
  const vec3 up_shift(0.0f, floor, 0.0f);

  Calibration cal;
  cal.height = rig.eye_height() / kEyeHeightRatio;
  IkState state, avatar_state;
  IkOutput out, avatar_out;
  std::unique_ptr<IkRig> avatar_rig;
  if (options.avatar && options.avatar_map) {
    avatar_rig = std::make_unique<IkRig>(*options.avatar, *options.avatar_map);
    if (!avatar_rig->valid()) {
      r.error = "the avatar: " + avatar_rig->error();
      return r;
    }
    r.avatar = true;
  }

  std::vector<std::vector<vec3>> sp;  // solved positions per evaluated frame
  std::vector<std::vector<vec3>> cpe;
  std::vector<double> times;
  std::vector<mat4> world, avatar_world;
  std::vector<Stat> per_joint(nj);
  std::vector<glm::dvec3> per_joint_bias(nj, glm::dvec3(0.0));
  const int up_leg[2] = {rig.node(Slot::leftUpperLeg), rig.node(Slot::rightUpperLeg)};
  Stat all, up, lo, hands, hands_reach, rot, avatar_hand, avatar_reach;
  double hands_reach_max = 0, drift = 0;
  size_t hand_frames = 0, reach_frames = 0, avatar_hand_frames = 0, avatar_reach_frames = 0;
  for (size_t f = first; f < clip.frame_count; ++f) {
    TrackingFrame tf;
    tf.head = headset_from_head(rig, cp[f][head_node] - up_shift, cr[f][head_node], 1.0f);
    tf.left = controller_from_hand(rig, 0, cp[f][hand_node[0]] - up_shift, cr[f][hand_node[0]]);
    tf.right = controller_from_hand(rig, 1, cp[f][hand_node[1]] - up_shift, cr[f][hand_node[1]]);
    const float step = f == first ? 0.0f : static_cast<float>(dt);
    auto t0 = std::chrono::steady_clock::now();
    solve(rig, options.solver, cal, tf, state, step, out);
    auto t1 = std::chrono::steady_clock::now();
    times.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    apply_ik_output(skeleton, rig, out, world);
    std::vector<vec3> pos(nj);
    for (size_t j = 0; j < nj; ++j) pos[j] = vec3(world[j][3]) + up_shift;
    // The clip's heading: right from the left hip joint to the right one, forward = up x right.
    vec3 right = cp[f][up_leg[1]] - cp[f][up_leg[0]];
    right.y = 0.0f;
    right = glm::length(right) > 1e-6f ? glm::normalize(right) : vec3(1, 0, 0);
    const vec3 forward = glm::cross(vec3(0, 1, 0), right);
    for (int j : joints) {
      const vec3 d = pos[j] - cp[f][j];
      double e = glm::length(d) * 100.0;
      all.add(e);
      per_joint[j].add(e);
      per_joint_bias[j] += glm::dvec3(glm::dot(d, right), d.y, glm::dot(d, forward)) * 100.0;
      rot.add(angle_deg(decompose(world[j]).rotation, cr[f][j]));
    }
    for (int j : upper) up.add(glm::length(pos[j] - cp[f][j]) * 100.0);
    for (int j : lower) lo.add(glm::length(pos[j] - cp[f][j]) * 100.0);
    for (int side = 0; side < 2; ++side) {
      const int ua = rig.node(side == 0 ? Slot::leftUpperArm : Slot::rightUpperArm);
      double e = glm::length(pos[hand_node[side]] - cp[f][hand_node[side]]) * 100.0;
      hands.add(e);
      ++hand_frames;
      // Reachable: between the folded and the stretched arm.
      const float a = rig.upper_arm_length(side), b = rig.forearm_length(side);
      const float d = glm::length(cp[f][hand_node[side]] - pos[ua]);
      if (d <= (a + b) * 0.999f && d >= std::abs(a - b) * 1.001f) {
        hands_reach.add(e);
        hands_reach_max = std::max(hands_reach_max, e);
        ++reach_frames;
      }
    }
    if (options.dump) {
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
      line += "}}\n";
      *options.dump << line;
    }
    sp.push_back(std::move(pos));
    cpe.push_back(cp[f]);

    if (avatar_rig) {
      const IkRig& ar = *avatar_rig;
      solve(ar, options.solver, cal, tf, avatar_state, step, avatar_out);
      apply_ik_output(*options.avatar, ar, avatar_out, avatar_world);
      for (int side = 0; side < 2; ++side) {
        const TrackedPose& target = side == 0 ? tf.left : tf.right;
        vec3 hand = vec3(avatar_world[ar.node(side == 0 ? Slot::leftHand : Slot::rightHand)][3]);
        vec3 shoulder = vec3(avatar_world[ar.node(side == 0 ? Slot::leftUpperArm : Slot::rightUpperArm)][3]);
        double e = glm::length(hand - target.position) * 100.0;
        avatar_hand.add(e);
        ++avatar_hand_frames;
        const float a = ar.upper_arm_length(side) * avatar_out.scale, b = ar.forearm_length(side) * avatar_out.scale;
        const float d = glm::length(target.position - shoulder);
        if (d <= (a + b) * 0.999f && d >= std::abs(a - b) * 1.001f) {
          avatar_reach.add(e);
          ++avatar_reach_frames;
        }
      }
      for (size_t s = 1; s < kBodySlotCount; ++s) {
        int ps = ar.parent_slot(slot_at(s));
        if (!ar.has(slot_at(s)) || ps < 0) continue;
        float rest = glm::length(ar.rest_position(slot_at(s)) - ar.rest_position(slot_at(ps))) * avatar_out.scale;
        if (rest < 1e-6f) continue;
        float now = glm::length(vec3(avatar_world[ar.node(slot_at(s))][3]) - vec3(avatar_world[ar.node(slot_at(ps))][3]));
        drift = std::max(drift, std::abs(static_cast<double>(now / rest) - 1.0));
      }
    }
  }
  Stat vel;
  for (size_t f = 1; f < sp.size(); ++f)
    for (int j : joints) vel.add(glm::length((sp[f][j] - sp[f - 1][j]) - (cpe[f][j] - cpe[f - 1][j])) / dt * 100.0);
  r.frames = sp.size();
  for (int j : joints) {
    r.per_joint_cm.emplace_back(clip.joints[j].name, per_joint[j].mean());
    r.per_joint_bias_cm.push_back(vec3(per_joint_bias[j] / double(std::max<size_t>(1, per_joint[j].n))));
  }
  r.mpjpe_cm = all.mean();
  r.upper_cm = up.mean();
  r.lower_cm = lo.mean();
  r.hands_cm = hands.mean();
  r.hands_reachable_cm = hands_reach.mean();
  r.hands_reachable_max_cm = hands_reach_max;
  r.reachable_fraction = hand_frames ? double(reach_frames) / hand_frames : 0.0;
  r.mpjre_deg = rot.mean();
  r.mpjve_cms = vel.mean();
  r.jitter = jitter_of(sp, joints, dt);
  r.clip_jitter = jitter_of(cpe, joints, dt);
  r.jitter_ratio = r.clip_jitter > 0 ? r.jitter / r.clip_jitter : 0.0;
  double sum = 0;
  for (double t : times) sum += t;
  r.solve_us_mean = sum / times.size();
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  r.solve_us_median = times[times.size() / 2];
  if (r.avatar) {
    r.avatar_hand_cm = avatar_hand.mean();
    r.avatar_hand_reachable_cm = avatar_reach.mean();
    r.avatar_reachable_fraction = avatar_hand_frames ? double(avatar_reach_frames) / avatar_hand_frames : 0.0;
    r.avatar_bone_drift = drift;
  }
  r.ok = true;
  return r;
}

}  // namespace embody
