#include "session/input_policy.hpp"

#include <algorithm>

namespace embody::server {

const char* input_kind_name(InputKind kind) {
  switch (kind) {
    case InputKind::hello: return "hello";
    case InputKind::join: return "join";
    case InputKind::set_avatar: return "set_avatar";
    case InputKind::calibrate: return "calibrate";
    case InputKind::ping: return "ping";
    case InputKind::pose: return "pose frame";
    case InputKind::voice: return "voice frame";
    case InputKind::count: break;
  }
  return "?";
}

InputPolicy::InputPolicy(double pose_rate, double voice_rate)
    : buckets_{TokenBucket(2, 5),    // hello: a corrected hello after a refusal or two
               TokenBucket(1, 3),    // join
               TokenBucket(2, 5),    // set_avatar: each is broadcast to the whole room
               TokenBucket(2, 5),    // calibrate
               TokenBucket(10, 30),  // ping
               TokenBucket(pose_rate, std::max(4.0, pose_rate / 4.0)),
               TokenBucket(voice_rate, std::max(4.0, voice_rate / 4.0))} {
  told_at_.fill(-1e9);
}

int InputPolicy::Window::add(double now) {
  if (now - start >= 1.0) {
    start = now;
    count = 0;
  }
  return ++count;
}

Admission InputPolicy::admit(InputKind kind, double now) {
  const size_t k = static_cast<size_t>(kind);
  if (buckets_[k].take(now)) return Admission::accept;
  if (drops_.add(now) > kMaxDropsPerSecond) {
    if (flood_reported_) return Admission::drop;
    flood_reported_ = true;
    return Admission::close_flooding;
  }
  if (now - told_at_[k] < 1.0) return Admission::drop;
  told_at_[k] = now;
  return Admission::drop_and_tell;
}

bool InputPolicy::over_error_budget(double now) { return errors_.add(now) > kMaxErrorsPerSecond; }

}  // namespace embody::server
