// Where a simulated user's trackers are at time t: synthetic (head sway and hand circles) or a
// BVH clip played from the user's own offset. Built once at start; sample() is const, allocation
// free and safe from any thread.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <embody/protocol/pose_frame.hpp>

namespace embody::sim {

class MotionSource {
 public:
  virtual ~MotionSource() = default;
  // The pose frame (flags, trackers, buttons; not seq or time) of user `user` at `t` seconds.
  virtual void sample(double t, size_t user, protocol::PoseFrame& out) const = 0;
  virtual std::string describe() const = 0;
};

// "synthetic" or a .bvh path. Returns nullptr and sets `error` ("walk.bvh: line 12: ...", "no
// head joint found") when a clip cannot be used.
std::unique_ptr<MotionSource> make_motion(const std::string& spec, std::string& error);

// The finger curls user `user` sends at `t` with --hands: both hands "tracked", each finger
// closing and opening at its own phase (a wave through the hand at 0.7 Hz), spreads swinging.
// Allocation free.
protocol::HandsBlock sim_hands(double t, size_t user);

// Where user `user` stands in its room (a grid, a metre apart, within a few metres of the origin).
protocol::Vec3 user_placement(size_t user);

}  // namespace embody::sim
