// Input policing for one client: a token bucket for every kind of message, the error budget, and
// the flood cut-off. Pure (time is passed in), one per session, used on the session's strand.
//
// Rates (per second / burst) are generous for a real client and small for an attacker: a client
// sets its avatar or joins a room a few times a minute, pings once a second, sends poses at its
// display rate (72-120 Hz). What passes a bucket is dropped; the client hears of it at most once
// a second per kind (rate_limited, or pose_rate / voice_rate for poses / voice frames); past kMaxDropsPerSecond drops in a
// second it is closed (1008): it is flooding, not lagging.
#pragma once

#include <array>
#include <cstddef>

#include "session/token_bucket.hpp"

namespace embody::server {

enum class InputKind : size_t { hello, join, set_avatar, calibrate, ping, pose, voice, count };

const char* input_kind_name(InputKind kind);

enum class Admission {
  accept,
  drop_and_tell,   // over its rate: dropped; send rate_limited (pose_rate for poses)
  drop,            // over its rate: dropped; the client was told less than a second ago
  close_flooding,  // past the drop cut-off: send a fatal rate_limited and close with 1008
};

class InputPolicy {
 public:
  static constexpr int kMaxErrorsPerSecond = 20;
  static constexpr int kMaxDropsPerSecond = 100;

  explicit InputPolicy(double pose_rate, double voice_rate = 60.0);

  Admission admit(InputKind kind, double now);
  // Counts one error sent to the client; true when that makes more than kMaxErrorsPerSecond in
  // the current second (the client is closed: it is not a client we can help).
  bool over_error_budget(double now);
  const TokenBucket& bucket(InputKind kind) const { return buckets_[static_cast<size_t>(kind)]; }

 private:
  struct Window {
    double start = -1e9;
    int count = 0;
    // Counts one event; returns the count in the current one-second window.
    int add(double now);
  };

  std::array<TokenBucket, static_cast<size_t>(InputKind::count)> buckets_;
  std::array<double, static_cast<size_t>(InputKind::count)> told_at_;
  Window drops_, errors_;
  bool flood_reported_ = false;
};

}  // namespace embody::server
