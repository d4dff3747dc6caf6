// A token bucket: `rate` tokens a second, at most `burst` saved up. Time is passed in (seconds on
// any monotonic clock), so the bucket is a pure value that tests drive with made-up clocks.
#pragma once

#include <algorithm>

namespace embody::server {

class TokenBucket {
 public:
  TokenBucket(double rate, double burst) : rate_(rate), burst_(burst), tokens_(burst) {}

  // Takes one token if there is one. The first call starts the clock with a full bucket.
  bool take(double now) {
    if (started_) tokens_ = std::min(burst_, tokens_ + rate_ * std::max(0.0, now - last_));
    started_ = true;
    last_ = now;
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
  }
  // When the bucket is full again if nothing more is taken: from then on it is the same as a
  // fresh one (a table of buckets may forget it). Before the first take: 0.
  double full_at() const { return started_ ? last_ + (burst_ - tokens_) / rate_ : 0.0; }
  double rate() const { return rate_; }
  double burst() const { return burst_; }

 private:
  double rate_, burst_, tokens_;
  double last_ = 0.0;
  bool started_ = false;
};

}  // namespace embody::server
