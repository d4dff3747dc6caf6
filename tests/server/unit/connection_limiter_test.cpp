#include "net/connection_limiter.hpp"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace embody::server {
namespace {

boost::asio::ip::address ip(const char* a) { return boost::asio::ip::make_address(a); }
AddressGroup group(const char* a) { return AddressGroup::of(ip(a)); }

TEST(ConnectionLimiter, HttpConnectionsAreCappedPerAddressGroupAndInAll) {
  std::atomic<int64_t> gauge{0};
  ConnectionLimiter limiter(5, 2, 10, &gauge);
  Refusal why = Refusal::none;
  std::vector<ConnectionSlot> held;
  held.push_back(limiter.acquire(ip("127.0.0.1"), why));
  held.push_back(limiter.acquire(ip("127.0.0.1"), why));
  EXPECT_FALSE(limiter.acquire(ip("127.0.0.1"), why));
  EXPECT_EQ(why, Refusal::per_address);
  held.push_back(limiter.acquire(ip("127.0.0.2"), why));  // another address
  EXPECT_TRUE(held.back());
  // An IPv6 /64 is one group: two of its addresses use it up.
  held.push_back(limiter.acquire(ip("2001:db8:1:2::1"), why));
  held.push_back(limiter.acquire(ip("2001:db8:1:2::9"), why));
  EXPECT_TRUE(held.back());
  EXPECT_EQ(limiter.open(), 5u);
  EXPECT_EQ(gauge.load(), 5);
  EXPECT_FALSE(limiter.acquire(ip("10.0.0.1"), why));
  EXPECT_EQ(why, Refusal::total);
  held.pop_back();  // one of the /64's two goes: another address in it may take its place
  EXPECT_EQ(limiter.open_from(group("2001:db8:1:2::5"), SlotKind::http), 1u);
  held.push_back(limiter.acquire(ip("2001:db8:1:2:ffff::1"), why));
  EXPECT_TRUE(held.back());
  EXPECT_FALSE(limiter.acquire(ip("2001:db8:1:2:ffff::2"), why));
  EXPECT_EQ(why, Refusal::total);  // checked first: the server is full again
  held.clear();
  EXPECT_EQ(limiter.open(), 0u);
  EXPECT_EQ(gauge.load(), 0);
}

TEST(ConnectionLimiter, WebSocketsAreCappedPerAddressGroupAndGiveTheirPlaceBack) {
  ConnectionLimiter limiter(100, 100, 3);
  Refusal why = Refusal::none;
  std::vector<ConnectionSlot> ws;
  for (int i = 0; i < 3; ++i) ws.push_back(limiter.acquire_websocket(group("127.0.0.1"), why));
  for (auto& s : ws) EXPECT_TRUE(s);
  EXPECT_FALSE(limiter.acquire_websocket(group("127.0.0.1"), why));
  EXPECT_EQ(why, Refusal::websockets_per_address);
  EXPECT_TRUE(
      limiter.acquire_websocket(group("127.0.0.2"), why));  // another address (given back at once)
  EXPECT_EQ(limiter.open(), 0u);                            // WebSockets are not HTTP slots
  // Given back on another thread (a connection ends wherever its last handler runs).
  std::thread([s = std::move(ws.back())]() mutable { s.release(); }).join();
  ws.pop_back();
  EXPECT_EQ(limiter.open_from(group("127.0.0.1"), SlotKind::websocket), 2u);
  ConnectionSlot again =
      limiter.acquire_websocket(group("::ffff:127.0.0.1"), why);  // the same address, mapped
  EXPECT_TRUE(again);
  EXPECT_EQ(again.kind(), SlotKind::websocket);
  EXPECT_FALSE(limiter.acquire_websocket(group("127.0.0.1"), why));
}

TEST(ConnectionLimiter, AnUpgradeSwapsItsHttpSlotForAWebSocketOne) {
  ConnectionLimiter limiter(10, 1, 1);
  Refusal why = Refusal::none;
  ConnectionSlot slot = limiter.acquire(ip("127.0.0.1"), why);
  ASSERT_TRUE(slot);
  // As HttpSession does at the upgrade: the WebSocket slot first, then the HTTP one goes.
  if (ConnectionSlot ws = limiter.acquire_websocket(slot.group(), why)) slot = std::move(ws);
  EXPECT_EQ(slot.kind(), SlotKind::websocket);
  EXPECT_EQ(limiter.open(), 0u);
  // The next connection from there is admitted over HTTP, but its upgrade is refused: it keeps
  // its HTTP slot, so that refused upgrades stay under the HTTP cap of the address.
  ConnectionSlot second = limiter.acquire(ip("127.0.0.1"), why);
  ASSERT_TRUE(second);
  if (ConnectionSlot ws = limiter.acquire_websocket(second.group(), why)) second = std::move(ws);
  EXPECT_EQ(why, Refusal::websockets_per_address);
  EXPECT_EQ(second.kind(), SlotKind::http);
  EXPECT_FALSE(limiter.acquire(ip("127.0.0.1"), why));
  second.release();
  slot.release();
  EXPECT_EQ(limiter.open_from(group("127.0.0.1"), SlotKind::http), 0u);
  EXPECT_EQ(limiter.open_from(group("127.0.0.1"), SlotKind::websocket), 0u);
}

}  // namespace
}  // namespace embody::server
