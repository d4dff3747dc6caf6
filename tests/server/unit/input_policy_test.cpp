#include "session/input_policy.hpp"

#include <gtest/gtest.h>

#include "session/token_bucket.hpp"

namespace embody::server {
namespace {

TEST(TokenBucket, StartsFullRefillsAtItsRateAndCapsAtItsBurst) {
  TokenBucket b(2.0, 5.0);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(b.take(100.0)) << i;
  EXPECT_FALSE(b.take(100.0));
  EXPECT_FALSE(b.take(100.4));  // 0.8 tokens
  EXPECT_TRUE(b.take(100.5));   // 1.0
  EXPECT_FALSE(b.take(100.5));
  // A long pause refills only up to the burst.
  int taken = 0;
  while (b.take(1000.0)) ++taken;
  EXPECT_EQ(taken, 5);
  // A clock that steps back never adds tokens.
  EXPECT_FALSE(b.take(999.0));
}

TEST(TokenBucket, SustainedRateIsTheRate) {
  TokenBucket b(72.0, 18.0);
  int taken = 0;
  for (int i = 0; i < 10000; ++i) taken += b.take(i / 1000.0);  // 1000 tries a second for 10 s
  EXPECT_NEAR(taken, 18 + 72 * 10, 2);
}

TEST(InputPolicy, EachKindHasItsOwnBucketAndTheClientIsToldOnceASecond) {
  InputPolicy p(150.0);
  // set_avatar: 5 at once, then dropped; told once, then silently dropped within the second.
  for (int i = 0; i < 5; ++i) EXPECT_EQ(p.admit(InputKind::set_avatar, 10.0), Admission::accept);
  EXPECT_EQ(p.admit(InputKind::set_avatar, 10.0), Admission::drop_and_tell);
  EXPECT_EQ(p.admit(InputKind::set_avatar, 10.1), Admission::drop);
  // Another kind is not affected.
  EXPECT_EQ(p.admit(InputKind::ping, 10.1), Admission::accept);
  EXPECT_EQ(p.admit(InputKind::pose, 10.1), Admission::accept);
  // A second later: a token again, and a new notice when it runs out.
  EXPECT_EQ(p.admit(InputKind::set_avatar, 11.2), Admission::accept);
  EXPECT_EQ(p.admit(InputKind::set_avatar, 11.2), Admission::accept);
  EXPECT_EQ(p.admit(InputKind::set_avatar, 11.2), Admission::drop_and_tell);
}

TEST(InputPolicy, AFloodIsClosedOnceAndOnlyPastTheCutOff) {
  InputPolicy p(150.0);
  int accepted = 0, closes = 0, drops = 0;
  for (int i = 0; i < 1000; ++i) {
    switch (p.admit(InputKind::ping, 5.0 + i * 1e-4)) {  // 1000 pings in 0.1 s
      case Admission::accept: ++accepted; break;
      case Admission::close_flooding: ++closes; break;
      default: ++drops; break;
    }
  }
  EXPECT_EQ(accepted, 30);  // the burst; the 0.0999 s of refill at 10/s is not yet a whole token
  EXPECT_EQ(closes, 1);
  EXPECT_EQ(drops, 1000 - accepted - closes);
  // A client that stays under the cut-off is never closed: 50 drops a second for 10 s.
  InputPolicy q(150.0);
  for (int s = 0; s < 10; ++s)
    for (int i = 0; i < 80; ++i) EXPECT_NE(q.admit(InputKind::ping, 100.0 + s + i / 100.0), Admission::close_flooding);
}

TEST(InputPolicy, ErrorBudgetIsTwentyASecond) {
  InputPolicy p(150.0);
  for (int i = 0; i < InputPolicy::kMaxErrorsPerSecond; ++i) EXPECT_FALSE(p.over_error_budget(1.0 + i * 0.01));
  EXPECT_TRUE(p.over_error_budget(1.5));
  EXPECT_FALSE(p.over_error_budget(2.6)) << "a new second starts a new budget";
}

TEST(InputPolicy, PoseBucketFollowsTheConfiguredRate) {
  InputPolicy p(100.0);
  EXPECT_DOUBLE_EQ(p.bucket(InputKind::pose).rate(), 100.0);
  EXPECT_DOUBLE_EQ(p.bucket(InputKind::pose).burst(), 25.0);
  InputPolicy slow(8.0);
  EXPECT_DOUBLE_EQ(slow.bucket(InputKind::pose).burst(), 4.0);
}

}  // namespace
}  // namespace embody::server
