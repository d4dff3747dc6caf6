// Full-body IK from a headset and two controllers. One IkRig per avatar (built once, read-only,
// shared by every user of that avatar); one IkState per user; solve() runs per user per tick and
// must not allocate.
//
// Tracker conventions (room space: metres, +Y up, floor at y = 0, glTF handedness):
// - head: the headset at the eyes; identity rotation looks toward -Z with +Y up (WebXR viewer).
// - left/right: the controller at the wrist joint; its -Z axis points along the fingers of an
//   open hand, its +Y axis toward the thumb (IkRig::hand_frame gives the rest hand in that frame).
#pragma once

#include <array>
#include <cstdint>

#include <embody/avatar/humanoid.hpp>
#include <embody/ik/rig.hpp>
#include <embody/avatar/math.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

struct TrackedPose {
  bool valid = false;
  vec3 position{0.0f};                       // metres, room space, Y up
  quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
};

// One client pose frame, already validated (finite, normalised, within reach of the room).
struct TrackingFrame {
  TrackedPose head, left, right;
  uint8_t left_grip = 0, left_trigger = 0, right_grip = 0, right_trigger = 0;
};

struct Calibration {
  float height = 1.7f;                       // the user's standing height, metres
  float arm_span = 0.0f;                     // fingertip to fingertip in a T, metres; 0: unknown
};

// Eye height over standing height (adult anthropometric mean): the avatar is scaled so that its
// eyes sit at height * kEyeHeightRatio.
inline constexpr float kEyeHeightRatio = 0.936f;
// Hand length (wrist to fingertip) over standing height (adult anthropometric mean): an arm span
// less two hands is the span of the wrists, where the controllers are.
inline constexpr float kHandLengthRatio = 0.108f;

// What one solve produces: enough to fill a snapshot entry.
struct IkOutput {
  std::array<quat, kBodySlotCount> local_rotation;  // per body slot (identity for absent slots)
  vec3 hips_translation{0.0f};               // the hips node's local translation
  vec3 root_position{0.0f};                  // avatar placement in the room
  quat root_rotation{1.0f, 0.0f, 0.0f, 0.0f};
  float scale = 1.0f;                        // uniform avatar scale (calibration)
  // Per side (0 left, 1 right): the factor the arm's bones are lengthened by so that the hand
  // reaches the controller (1: none; kArmStretchMin..kArmStretchMax). apply_ik_output and the
  // clients multiply the rest translations of the arm's lower nodes by it (PROTOCOL.md).
  std::array<float, 2> arm_stretch{1.0f, 1.0f};
};

// Bounds of IkOutput::arm_stretch. A realistic avatar on a real user stays near 1.0-1.35; the
// bounds are as wide as the corpus's cartoons need to put their hands on the controllers: a chibi
// whose arms are 0.6 of its user's (fitted ~1.65, up to ~1.93 reaching out), a robot whose forearm
// is twice its upper arm and whose arms are twice its user's (fitted ~0.47; it folds no nearer
// than the forearm less the upper arm, so a fist at the chin takes ~0.35). The wire carries up to
// 65535 / 32768 (PROTOCOL.md 4.4).
inline constexpr float kArmStretchMin = 0.35f, kArmStretchMax = 1.95f;

// Per-user solver memory: fixed size, no heap. A default-constructed state (or reset()) makes
// the next solve recalibrate and start from a standing pose under the headset.
struct IkState {
  bool initialised = false;
  float scale = 1.0f;
  float calibrated_height = 0.0f;
  float calibrated_arm_span = -1.0f;          // the arm span the hands' arm_fit was set for
  float time = 0.0f;                          // seconds since reset
  float body_yaw = 0.0f;                      // radians about +Y; 0 faces -Z
  float lean_keep = 1.0f;                     // share of the torso's lean kept (less: a controller was out of reach)
  TrackedPose head;                           // last accepted headset pose (held when lost)
  struct Hand {
    bool ever_valid = false;
    float lost_for = 0.0f;                    // seconds since the controller went missing
    vec3 held_position{0.0f};                 // head-relative (head yaw removed, from the head)
    quat held_rotation{1, 0, 0, 0};           // head-yaw-relative
    vec3 pole{0.0f};                          // smoothed elbow direction, room space
    float arm_fit = 1.0f;                     // the calibrated arm length factor (arm_fit())
  };
  std::array<Hand, 2> hands{};
  struct Foot {
    vec3 planted{0.0f};                       // ankle on the floor, room space
    float planted_yaw = 0.0f;
    vec3 from{0.0f}, to{0.0f};
    float from_yaw = 0.0f, to_yaw = 0.0f;
    float step_t = 1.0f;                      // 0..1 while stepping, 1 when planted
    float duration = 0.45f;                   // of the current step, seconds
  };
  std::array<Foot, 2> feet{};
  int last_step = 1;                          // the foot that stepped last
  vec3 body_velocity{0.0f};                   // the body's travel: head velocity smoothed over a step
  vec3 last_head{0.0f};                       // head joint last tick (room)
  vec3 head_velocity{0.0f};                   // lightly smoothed: the gait's sway and bob
  float head_vy_prev = 0.0f;
  float head_y_peak = 0.0f;                   // highest head joint since the bob's last low point
  float since_bob = 0.0f;                     // seconds since the head's last low point
  float bob_period = 0.0f;                    // seconds between low points while walking, 0 unknown

  void reset() { *this = IkState{}; }
};

// Solves one tick with the full solver (common/ik/solver.cpp; the baseline it is measured against:
// common/eval/baseline_solver.hpp). Never allocates, never throws; with an invalid rig it writes the rest pose.
// A pose with valid == false is treated as lost: the head holds its last pose, a hand holds and
// then relaxes to the side. dt in seconds (clamped to a sane range).
void solve(const IkRig& rig, const Calibration& calibration, const TrackingFrame& tracking, IkState& state, float dt,
           IkOutput& out);

// The headset / controller pose a tracker rigidly attached to this rig would report, given the
// posed world pose (room space) of the head or hand node. Used by evaluation and tests.
// `node_rotation` is the proper-rotation part of that node's world transform (placement included)
// and `scale` the avatar's uniform scale. side: 0 left, 1 right. An arm without a hand bone: the
// forearm's tail (wrist_position, apply_output.hpp) and the forearm node's rotation.
// The factor per side (0 left, 1 right) that makes the avatar's arm, shoulder joint to wrist, as
// long as the user's at `scale`: the user's wrist span (arm_span less two hands) less the avatar's
// scaled shoulder width, halved, over the avatar's scaled arm; within kArmStretchMin..Max. 1 for an
// unknown (0) arm span. solve() sets it at calibration; the solver stretches further, up to
// kArmStretchMax, while a controller is beyond the arm's reach.
std::array<float, 2> arm_fit(const IkRig& rig, const Calibration& calibration, float scale);

TrackedPose headset_from_head(const IkRig& rig, const vec3& head_position, const quat& node_rotation, float scale);
TrackedPose controller_from_hand(const IkRig& rig, int side, const vec3& hand_position, const quat& node_rotation);

}  // namespace embody
