// Per-avatar finger geometry, measured once from the rest pose and published in the avatar catalog
// (/api/avatars `fingers`): which nodes each finger has, and the axis each joint curls and spreads
// about, so that every client poses a pinch, a point and a fist the same way from the per-finger
// curls on the wire. pose_fingers() is the formula the web client applies (assets/web/js/avatars.js
// poseFingers), mirrored here so the C++ tests hold every avatar's geometry to it.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/math.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

// The wire's finger order (the hands block): thumb, index, middle, ring, little.
inline constexpr int kFingerCount = 5;
inline constexpr int kFingerJointsMax = 3;

// One joint of a finger. Axes are unit vectors in the glTF parent node's rest frame, so that the
// joint's local rotation is axisAngle(spread_axis, spread) * axisAngle(curl_axis, curl) * rest
// rotation, whatever the parent does; curl = open + c / 255 * max_curl.
struct FingerJoint {
  int node = -1;
  vec3 curl_axis{1, 0, 0};     // a positive turn moves the finger toward the palm
  float open = 0.0f;           // radians at curl 0: straightens a joint the rest pose bends (<= 0)
  float max_curl = 0.0f;       // radians from there to curl 255
  vec3 spread_axis{0, 0, 0};   // base joint only (0 elsewhere): + away from the middle finger
  float max_spread = 0.0f;     // radians at spread 127; 0 on the outer joints
};

struct FingerChain {
  int finger = 0;                    // 0 thumb .. 4 little
  std::vector<FingerJoint> joints;   // base first, 1..kFingerJointsMax
};

struct FingerRig {
  // sides[0] left, sides[1] right; fingers the avatar lacks are absent, the rest in wire order.
  std::array<std::vector<FingerChain>, 2> sides;
  bool empty() const { return sides[0].empty() && sides[1].empty(); }
};

// One finger's curls as the wire's hands block carries them.
struct FingerCurl {
  uint8_t base = 0;   // joint 0: 0 straight .. 255 fully curled
  uint8_t tip = 0;    // joints 1 and 2 together
  int8_t spread = 0;  // joint 0 sideways, -127..127 of max_spread
};
using HandCurls = std::array<FingerCurl, kFingerCount>;
// (A hand without hand tracking gets its curls from its buttons: protocol/hands_block.hpp
// curls_from_buttons, the rule the server applies and the web client mirrors.)

// Measures the fingers of both hands. Never throws; a side without fingers is empty.
FingerRig build_finger_rig(const Skeleton& skeleton, const HumanoidMap& map);

struct FingerRotation {
  int node = -1;
  quat local{1, 0, 0, 0};   // the node's new local rotation
};

// The local rotations of one side's finger joints for `curls` (appended to `out`), as the web
// client computes them: base joint angle = open + base / 255 * max_curl, outer joints open + tip /
// 255 * max_curl, spread = spread / 127 * max_spread.
void pose_fingers(const FingerRig& rig, const Skeleton& skeleton, int side, const HandCurls& curls,
                  std::vector<FingerRotation>& out);

}  // namespace embody
