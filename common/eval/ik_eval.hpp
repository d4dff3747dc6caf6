// IK evaluation on motion capture: plays a BVH clip, feeds the headset and controller poses a
// tracker rigidly attached to the clip's head and wrists would report, solves on the clip's own
// skeleton (and optionally on another avatar) and compares with the captured motion.
#pragma once

#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include <embody/eval/bvh.hpp>
#include <embody/avatar/humanoid.hpp>
#include <embody/eval/baseline_solver.hpp>
#include <embody/eval/joint_limits.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

struct IkEvalOptions {
  Solver solver = Solver::full;
  const Skeleton* avatar = nullptr;          // retarget onto this avatar too (optional)
  const HumanoidMap* avatar_map = nullptr;
  std::ostream* dump = nullptr;              // one JSON line per frame: solved joint positions
};

struct IkEvalResult {
  bool ok = false;
  std::string error;
  size_t frames = 0;                         // frames evaluated
  size_t skipped = 0;                        // leading frames dropped (a synthetic rest pose jump)
  double floor = 0.0;                        // the clip's floor height, metres
  double mpjpe_cm = 0, upper_cm = 0, lower_cm = 0, hands_cm = 0;
  double hands_reachable_cm = 0;             // hands, frames where the target was within reach
  double hands_reachable_max_cm = 0;
  double reachable_fraction = 0;             // of hand-frames
  double mpjre_deg = 0, mpjve_cms = 0;
  double stretch_max = 1;                    // the largest arm stretch the clip's own skeleton took
  // Foot skating: the mean horizontal speed of an ankle while it is within 2 cm of its standing
  // height (on the ground), cm/s; the solve's and the clip's own.
  double foot_skate_cms = 0, clip_foot_skate_cms = 0;
  double jitter = 0, clip_jitter = 0, jitter_ratio = 0;  // mean |third difference| / dt^3, m/s^3
  double solve_us_mean = 0, solve_us_median = 0;
  std::vector<std::pair<std::string, double>> per_joint_cm;  // mean position error per joint
  // Per joint (same order as per_joint_cm): the mean signed error (solved - clip) in the clip's
  // heading frame (x: the subject's right, y: up, z: forward; from the clip's hip joints), cm.
  std::vector<vec3> per_joint_bias_cm;
  // The calibration a client would send for the clip's subject (client_calibration).
  Calibration calibration;
  // With an avatar.
  bool avatar = false;
  double avatar_hand_cm = 0, avatar_hand_reachable_cm = 0, avatar_reachable_fraction = 0;
  double avatar_hand_max_cm = 0, avatar_hand_reachable_max_cm = 0;
  double avatar_hand_within_1cm = 0;         // share of hand-frames with the wrist within 1 cm of its controller
  double avatar_head_cm = 0, avatar_head_max_cm = 0;  // the avatar's eyes from the headset
  double avatar_stretch_min = 1, avatar_stretch_max = 1;  // arm stretch used, over sides and frames
  double avatar_arm_fit[2] = {1, 1};         // the calibrated arm length factor per side
  size_t avatar_limit_violations = 0;        // frames with an elbow or knee bent the wrong way past the tolerance
  double avatar_worst_bend_deg = 0;          // the most wrong-way bend seen (a negative bend, 0 if none)
  double avatar_bone_drift = 0;              // max relative bone length change (the stretched arms excluded)
};

// Issue 17's targets for an avatar on a clip: hands within 1 cm of the controllers on >= 99% of
// hand-frames, eyes within 1 cm of the headset, no joint-limit violation, the stretch in bounds.
bool meets_avatar_targets(const IkEvalResult& r);

// What a client measures of a user with the clip skeleton's proportions, standing and then
// holding a T (the web client's calibration step): the height from the eyes, the arm span from the
// wrists (the shoulders' width and both straight arms) plus two hands (kHandLengthRatio).
Calibration client_calibration(const IkRig& user);

// `map` is the clip skeleton's humanoid map (from classify()). Never throws.
IkEvalResult evaluate_ik(const BvhClip& clip, const Skeleton& skeleton, const HumanoidMap& map,
                         const IkEvalOptions& options);

}  // namespace embody
