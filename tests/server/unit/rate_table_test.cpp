#include "session/rate_table.hpp"

#include <gtest/gtest.h>

#include <string>

namespace embody::server {
namespace {

using Verdict = RateTable::Verdict;

AddressGroup group(const std::string& address) {
  return AddressGroup::of(boost::asio::ip::make_address(address));
}

// The i-th of many distinct IPv4 addresses (10.x.y.z).
AddressGroup nth_v4(uint32_t i) {
  return AddressGroup::of(boost::asio::ip::address_v4(0x0a000000u + i));
}

// The i-th of many distinct IPv6 /64s (2001:db8:i::1).
AddressGroup nth_v6(uint32_t i) {
  boost::asio::ip::address_v6::bytes_type b{};
  b[0] = 0x20, b[1] = 0x01, b[2] = 0x0d, b[3] = 0xb8;
  b[4] = static_cast<uint8_t>(i >> 24), b[5] = static_cast<uint8_t>(i >> 16);
  b[6] = static_cast<uint8_t>(i >> 8), b[7] = static_cast<uint8_t>(i);
  b[15] = 1;
  return AddressGroup::of(boost::asio::ip::address_v6(b));
}

TEST(RateTable, AGroupHasItsBurstThenItsRate) {
  RateTable t(6.0 / 60.0, 6);  // uploads: 6 a minute, as many at once
  const AddressGroup a = group("203.0.113.7");
  for (int i = 0; i < 6; ++i) EXPECT_EQ(t.take(a, 100.0), Verdict::taken) << i;
  EXPECT_EQ(t.take(a, 100.0), Verdict::empty);
  EXPECT_EQ(t.take(a, 105.0), Verdict::empty);  // half a token back
  EXPECT_EQ(t.take(a, 110.1), Verdict::taken);  // one token back after 10 s
  EXPECT_EQ(t.take(a, 110.2), Verdict::empty);
  EXPECT_EQ(t.take(group("203.0.113.8"), 110.2), Verdict::taken);  // another address has its own
}

TEST(RateTable, AnIpv6Slash64IsOneBucket) {
  RateTable t(1.0 / 60.0, 2);
  EXPECT_EQ(t.take(group("2001:db8:1:2::1"), 0.0), Verdict::taken);
  EXPECT_EQ(t.take(group("2001:db8:1:2::2"), 0.0), Verdict::taken);
  EXPECT_EQ(t.take(group("2001:db8:1:2:dead:beef:0:1"), 0.0), Verdict::empty);  // same /64
  EXPECT_EQ(t.take(group("2001:db8:1:3::1"), 0.0), Verdict::taken);             // the next /64
  EXPECT_EQ(t.take(group("::ffff:192.0.2.1"), 0.0), Verdict::taken);
  EXPECT_EQ(t.take(group("192.0.2.1"), 0.0), Verdict::taken);
  EXPECT_EQ(t.take(group("192.0.2.1"), 0.0), Verdict::empty);  // mapped = IPv4
}

// The trigger of issue 26: the old table was cleared whole at 10,000 addresses, so an attacker
// rotating through addresses gave a drained one its burst back.
TEST(RateTable, TwentyThousandRotatingAddressesDoNotResetADrainedBucket) {
  RateTable t(6.0 / 60.0, 6);
  const AddressGroup drained = group("198.51.100.1");
  double now = 1000.0;
  for (int i = 0; i < 6; ++i) ASSERT_EQ(t.take(drained, now), Verdict::taken);
  ASSERT_EQ(t.take(drained, now), Verdict::empty);
  // 20,000 other addresses over 5 s (IPv4 and IPv6 /64s alike), each taking one token.
  for (uint32_t i = 0; i < 20000; ++i) {
    now += 0.00025;
    ASSERT_EQ(t.take(i % 2 ? nth_v4(i) : nth_v6(i), now), Verdict::taken) << i;
  }
  EXPECT_GE(t.size(), 20001u);  // none refilled yet (one token back takes 10 s): all held
  EXPECT_EQ(t.take(drained, now), Verdict::empty);  // 5 s: still no token
  now = 1000.0 + 10.5;
  EXPECT_EQ(t.take(drained, now), Verdict::taken);  // its rate, and no more
  EXPECT_EQ(t.take(drained, now), Verdict::empty);
}

TEST(RateTable, RefilledBucketsAreForgottenAndOnlyThose) {
  RateTable t(1.0, 3);
  const AddressGroup drained = group("198.51.100.1");
  for (int i = 0; i < 3; ++i) t.take(drained, 0.0);
  for (uint32_t i = 0; i < 1000; ++i) t.take(nth_v4(i), 0.0);  // one token each: full again at 1 s
  EXPECT_EQ(t.size(), 1001u);
  // At 1.5 s the 1000 have refilled: each take forgets kForgetPerTake of them, never more.
  EXPECT_EQ(t.take(nth_v4(5000), 1.5), Verdict::taken);
  EXPECT_EQ(t.size(), 1001u - RateTable::kForgetPerTake + 1);
  for (uint32_t i = 1; i < 40; ++i) t.take(nth_v4(5000 + i), 1.5);
  EXPECT_EQ(t.size(), 41u);  // the 40 new ones, and the drained one (full at 3 s) is held
  EXPECT_EQ(t.take(drained, 1.5), Verdict::taken);  // 1.5 tokens back, not 3
  EXPECT_EQ(t.take(drained, 1.5), Verdict::empty);
}

TEST(RateTable, PastTheHardBoundNewGroupsAreRefusedAndNoLimitIsForgotten) {
  RateTable t(6.0 / 60.0, 6, 100);
  const AddressGroup drained = group("198.51.100.1");
  for (int i = 0; i < 6; ++i) t.take(drained, 0.0);
  for (uint32_t i = 0; i < 99; ++i) ASSERT_EQ(t.take(nth_v4(i), 0.1), Verdict::taken);
  EXPECT_EQ(t.size(), 100u);
  for (uint32_t i = 100; i < 20100; ++i) ASSERT_EQ(t.take(nth_v4(i), 1.0), Verdict::table_full);
  EXPECT_EQ(t.size(), 100u);
  EXPECT_EQ(t.take(drained, 1.0), Verdict::empty);    // still drained
  EXPECT_EQ(t.take(nth_v4(3), 1.0), Verdict::taken);  // a group in the table still has its bucket
  // Once buckets refill (one token: 10 s), their places are free again.
  EXPECT_EQ(t.take(nth_v4(50000), 10.2), Verdict::taken);
  EXPECT_EQ(t.take(drained, 10.2), Verdict::taken);
}

TEST(RateTable, AFullTableWhoseBucketsAllRefillFreesPlacesAtOnce) {
  // At the bound, every bucket refilled at the same moment: the next take forgets a few (not all
  // 5000 under its lock) and is admitted, and so is everyone after it.
  RateTable t(1.0, 1, 5000);
  for (uint32_t i = 0; i < 5000; ++i) ASSERT_EQ(t.take(nth_v4(i), 0.0), Verdict::taken);
  EXPECT_EQ(t.take(nth_v6(1), 0.5), Verdict::table_full);
  for (uint32_t i = 0; i < 5000; ++i) ASSERT_EQ(t.take(nth_v6(i), 2.0), Verdict::taken) << i;
  EXPECT_LE(t.size(), 5000u);
}

}  // namespace
}  // namespace embody::server
