// Regression tests for issue 13's cluster triggers, against real embody-server nodes and a real
// redis-server, each asserting the redesign's behaviour (README.md, Security and Architecture):
//   3. ghost members with --redis (hello then an immediate TCP close: 97 of 100 stayed);
//   4. claims of rooms that never got a local user (a bye before the claim came back,
//      too_many_rooms) are released;
//   5. a room whose lease another node took is fenced: its users are redirected to the new owner,
//      and so are new joins.
// Leases are 900 ms (renewed every 300 ms) so that "3x the lease" stays short.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "client_helpers.hpp"
#include "cluster_helpers.hpp"
#include "redis_process.hpp"
#include "server_process.hpp"
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr unsigned kLeaseMs = 900;

std::string keys_text(const std::vector<std::string>& keys) {
  std::string s;
  for (size_t i = 0; i < keys.size() && i < 10; ++i) s += keys[i] + " ";
  return s + (keys.size() > 10 ? "..." : "");
}

class ClusterReliabilityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!redis_available()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
    redis_ = std::make_unique<RedisProcess>();
  }
  // A node on the test's Redis, named `id`, with a 900 ms lease and `extra` flags.
  std::unique_ptr<ServerProcess> node(const std::string& id, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"--redis", redis_->address(), "--node-id", id,
                                     "--lease-ms", std::to_string(kLeaseMs)};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<ServerProcess>(args);
  }
  std::unique_ptr<RedisProcess> redis_;
};

// ---------------------------------------------------------------------------------------------
// Trigger 3 with --redis: a hello whose claim goes through Redis leaves a much wider window
// between the hello and the room's join (the claim), and before the redesign many such sessions
// stayed in their room after their TCP close. After: none does.
TEST_F(ClusterReliabilityTest, HelloThenImmediateCloseLeavesNoGhost) {
  auto server = node("node-a");
  const uint16_t port = server->port();
  // Four threads of 100 tries: the directory's one thread then has a queue of claims, which
  // widens the window (on the old server here: 6 of 100 stayed with one thread, 5 to 63 of 400
  // with four; the issue saw 97 of 100).
  constexpr int kThreads = 4, kTries = 100;
  const int done = hello_then_drop(port, "ghost", kThreads, kTries);
  EXPECT_GE(done, kThreads * kTries * 9 / 10);
  EXPECT_EQ(gauge_settles(port, "embody_connections", 0, 10s), 0);
  const double users = gauge_settles(port, "embody_users", 0, 3s);
  const double rooms = gauge_settles(port, "embody_rooms", 0, 3s);
  std::printf("[ ghost, redis ] %d hello+close; then users %.0f, rooms %.0f\n", done, users, rooms);
  EXPECT_EQ(users, 0) << "ghost members stayed";
  EXPECT_EQ(rooms, 0);
  WsClient fresh;
  fresh.connect(port);
  fresh.send_text(hello("fresh", "ghost"));
  auto w = next_of(fresh, {"welcome", "redirect", "error"});
  ASSERT_EQ(w.value("type", ""), "welcome") << w.dump();
  EXPECT_EQ(w["peers"].size(), 0u) << "peers nobody is connected as: " << w["peers"].dump();
}

// ---------------------------------------------------------------------------------------------
// Trigger 4a. hello then bye at once: the bye is handled before the claim comes back, so no room
// is ever created for it. Before: the claim stayed in Redis, renewed for ever (93 of 100 keys
// there after 3x the lease). After: released.
TEST_F(ClusterReliabilityTest, ClaimsOfRoomsNeverCreatedAreReleased) {
  auto server = node("node-a");
  const uint16_t port = server->port();
  const std::string bye = R"({"type":"bye"})";
  for (int i = 0; i < 100; ++i) {
    WsClient c;
    c.connect(port);
    c.send_text(hello("hasty", "c" + std::to_string(i)));
    c.send_text(bye);
    c.read_until([](const WsMessage&) { return false; }, 2s);  // until the server closes it
  }
  ASSERT_EQ(gauge_settles(port, "embody_connections", 0, 10s), 0);
  const auto closed_at = Clock::now();
  // No key may remain once 3x the lease has passed (polled until then, plus a margin for a
  // loaded machine).
  std::vector<std::string> keys;
  eventually(
      [&] {
        keys = redis_keys(redis_->port(), "embody:room:*");
        return keys.empty();
      },
      std::chrono::milliseconds(3 * kLeaseMs + 500));
  std::printf("[ claims ] %zu embody:room:* keys %.1f s after the last close\n", keys.size(),
              std::chrono::duration<double>(Clock::now() - closed_at).count());
  EXPECT_TRUE(keys.empty()) << keys.size() << " claims of rooms with no users: " << keys_text(keys);
}

// Trigger 4b. A claim made for a hello that --max-rooms then refuses (too_many_rooms) is
// released; the claim of the room that is hosted stays.
TEST_F(ClusterReliabilityTest, ClaimRefusedByTooManyRoomsIsReleased) {
  auto server = node("node-a", {"--max-rooms", "1"});
  const uint16_t port = server->port();
  WsClient a, b;
  join(a, port, "a", "R0");
  b.connect(port);
  b.send_text(hello("b", "R1"));
  auto e = next_of(b, {"welcome", "redirect", "error"});
  ASSERT_EQ(e.value("code", ""), "too_many_rooms") << e.dump();
  const bool released = eventually([&] { return redis_get(redis_->port(), "embody:room:R1").empty(); },
                                   std::chrono::milliseconds(3 * kLeaseMs + 500));
  EXPECT_TRUE(released) << "embody:room:R1 is still claimed by '" << redis_get(redis_->port(), "embody:room:R1") << "'";
  EXPECT_EQ(redis_get(redis_->port(), "embody:room:R0"), "node-a") << "the hosted room lost its claim";
}

// ---------------------------------------------------------------------------------------------
// Trigger 5. Node A hosts room R; its lease is then taken by node B (the test writes the key as
// B would after a partition). The redesign fences the room on A: its users get redirect to B's
// URL and are closed, and a new hello for R on A is redirected too. Before: A's renewal only
// dropped the room from its own list and went on serving it: two nodes serving one room.
TEST_F(ClusterReliabilityTest, SplitBrainHealsByRedirectingToTheNewOwner) {
  auto a_node = node("node-a");
  auto b_node = node("node-b");
  // Both nodes have registered (their node keys carry their URLs).
  ASSERT_TRUE(eventually([&] { return !redis_get(redis_->port(), "embody:node:node-b").empty(); }, 5s));
  WsClient user;
  user.connect(a_node->port());
  user.send_text(hello("user", "R"));
  auto w = next_of(user, {"welcome", "redirect", "error"});
  ASSERT_EQ(w.value("type", ""), "welcome") << w.dump();
  ASSERT_EQ(redis_get(redis_->port(), "embody:room:R"), "node-a");

  ASSERT_TRUE(redis_set_px(redis_->port(), "embody:room:R", "node-b", 10000));
  // A renews every 300 ms and finds the room taken: within ~2 s its user is sent to B.
  auto r = next_of(user, {"redirect"}, 3s);
  EXPECT_FALSE(r.is_null()) << "node A went on serving a room node B owns (no redirect in 3 s)";
  if (!r.is_null()) {
    EXPECT_EQ(port_of(r["url"]), b_node->port()) << r.dump();
    user.read_until([](const WsMessage&) { return false; }, 2s);
    EXPECT_TRUE(user.closed());
    EXPECT_EQ(user.close_code(), 1000);
  }

  // A new hello for R on node A: redirected to B, not welcomed.
  WsClient late;
  late.connect(a_node->port());
  late.send_text(hello("late", "R"));
  auto m = next_of(late, {"welcome", "redirect", "error"});
  ASSERT_EQ(m.value("type", ""), "redirect") << m.dump();
  EXPECT_EQ(port_of(m["url"]), b_node->port());
}

}  // namespace
}  // namespace embody::test
