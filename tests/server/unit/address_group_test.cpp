#include "session/address_group.hpp"

#include <gtest/gtest.h>

#include <unordered_set>

namespace embody::server {
namespace {

AddressGroup group(const char* address) {
  return AddressGroup::of(boost::asio::ip::make_address(address));
}

TEST(AddressGroup, AnIpv4AddressIsItsOwnGroup) {
  EXPECT_EQ(group("203.0.113.7"), group("203.0.113.7"));
  EXPECT_NE(group("203.0.113.7"), group("203.0.113.8"));
  EXPECT_NE(group("127.0.0.1"), group("127.0.0.2"));
  EXPECT_TRUE(group("203.0.113.7").is_v4());
  EXPECT_EQ(group("203.0.113.7").to_string(), "203.0.113.7");
}

TEST(AddressGroup, AnIpv4MappedIpv6AddressCountsAsItsIpv4Address) {
  // What a dual-stack socket (--host ::) reports for an IPv4 peer.
  EXPECT_EQ(group("::ffff:203.0.113.7"), group("203.0.113.7"));
  EXPECT_TRUE(group("::ffff:203.0.113.7").is_v4());
  EXPECT_EQ(group("::ffff:203.0.113.7").to_string(), "203.0.113.7");
  EXPECT_NE(group("::ffff:203.0.113.7"), group("::ffff:203.0.113.8"));
}

TEST(AddressGroup, Ipv6IsGroupedByItsFirst64Bits) {
  // One subscriber's /64: every interface identifier in it is the same group.
  EXPECT_EQ(group("2001:db8:1:2::1"), group("2001:db8:1:2:ffff:ffff:ffff:ffff"));
  EXPECT_EQ(group("2001:db8:1:2::1"), group("2001:db8:1:2:abcd:1234:5678:9abc"));
  EXPECT_EQ(group("2001:db8:1:2::1").to_string(), "2001:db8:1:2::/64");
  EXPECT_FALSE(group("2001:db8:1:2::1").is_v4());
  // The next /64, and one that differs in its first bit, are other groups.
  EXPECT_NE(group("2001:db8:1:2::1"), group("2001:db8:1:3::1"));
  EXPECT_NE(group("2001:db8:1:2::1"), group("a001:db8:1:2::1"));
}

TEST(AddressGroup, NoIpv4GroupEqualsAnIpv6One) {
  // ::/64 holds ::1 and the old IPv4-compatible ::a.b.c.d; neither is the IPv4 address.
  EXPECT_NE(group("::1"), group("0.0.0.1"));
  EXPECT_NE(group("::203.0.113.7"), group("203.0.113.7"));
  EXPECT_NE(group("::"), group("0.0.0.0"));
  EXPECT_EQ(group("::1"), AddressGroup{});  // an unreadable address counts as ::/64
}

TEST(AddressGroup, EqualGroupsHashAlikeAndDistinctOnesSpread) {
  EXPECT_EQ(group("2001:db8::1").hash(), group("2001:db8::2").hash());
  EXPECT_EQ(group("::ffff:10.0.0.1").hash(), group("10.0.0.1").hash());
  std::unordered_set<size_t> hashes;
  for (int i = 0; i < 1000; ++i)
    hashes.insert(
        group(("10.0." + std::to_string(i / 256) + "." + std::to_string(i % 256)).c_str()).hash());
  EXPECT_EQ(hashes.size(), 1000u);
}

}  // namespace
}  // namespace embody::server
