// Several real embody-server nodes with a real redis-server as their room directory.
#include <gtest/gtest.h>
#include <hiredis/hiredis.h>

#include <nlohmann/json.hpp>

#include "cluster_helpers.hpp"
#include "redis_process.hpp"
#include "server_process.hpp"
#include <embody/protocol/snapshot_frame.hpp>
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

// Joins through `entry`, retrying until some live node takes the user or `within` passes.
std::optional<json> join_retrying(WsClient& c, uint16_t entry, const std::string& name, const std::string& room,
                                  uint16_t& landed, std::chrono::milliseconds within) {
  const auto deadline = std::chrono::steady_clock::now() + within;
  while (std::chrono::steady_clock::now() < deadline) {
    if (auto w = join_following(c, entry, name, room, landed)) return w;
    std::this_thread::sleep_for(100ms);
  }
  return std::nullopt;
}

bool sees(WsClient& c, uint32_t other, std::chrono::milliseconds within = 2s) {
  return c
      .read_until(
          [&](const WsMessage& m) {
            if (!m.binary) return false;
            auto s = protocol::decode_snapshot(m.bytes());
            if (!s) return false;
            for (const auto& e : s->entries)
              if (e.id == other) return true;
            return false;
          },
          within)
      .has_value();
}

class ClusterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!redis_available()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
    redis_ = std::make_unique<RedisProcess>();
    for (const char* id : {"node-a", "node-b"})
      nodes_.push_back(std::make_unique<ServerProcess>(
          std::vector<std::string>{"--redis", redis_->address(), "--node-id", id, "--lease-ms", "1500"}));
  }
  std::unique_ptr<RedisProcess> redis_;
  std::vector<std::unique_ptr<ServerProcess>> nodes_;
};

TEST_F(ClusterTest, UsersOfOneRoomEndOnOneNodeAndSeeEachOther) {
  WsClient a, b;
  uint16_t la = 0, lb = 0;
  auto wa = join_following(a, nodes_[0]->port(), "alice", "shared", la);
  ASSERT_TRUE(wa);
  auto wb = join_following(b, nodes_[1]->port(), "bob", "shared", lb);  // redirected to alice's node
  ASSERT_TRUE(wb);
  EXPECT_EQ(la, nodes_[0]->port());
  EXPECT_EQ(lb, la);
  ASSERT_EQ((*wb)["peers"].size(), 1u);
  EXPECT_EQ((*wb)["peers"][0]["id"], (*wa)["id"]);
  EXPECT_TRUE(sees(a, (*wb)["id"]));
  EXPECT_TRUE(sees(b, (*wa)["id"]));
  EXPECT_EQ(redis_get(redis_->port(), "embody:room:shared"), "node-a");
  // A different room may live on the other node.
  WsClient c;
  uint16_t lc = 0;
  ASSERT_TRUE(join_following(c, nodes_[1]->port(), "carol", "other", lc));
  EXPECT_EQ(lc, nodes_[1]->port());
}

TEST_F(ClusterTest, KilledOwnerUsersAreBackOnTheOtherNodeWithinFiveSeconds) {
  WsClient a, b;
  uint16_t la = 0, lb = 0;
  ASSERT_TRUE(join_following(a, nodes_[0]->port(), "alice", "phoenix", la));
  ASSERT_TRUE(join_following(b, nodes_[1]->port(), "bob", "phoenix", lb));
  ASSERT_EQ(la, nodes_[0]->port());
  nodes_[0]->kill_hard();
  const auto killed = std::chrono::steady_clock::now();
  // Both notice the drop and come back through the surviving node.
  a.read_until([](const WsMessage&) { return false; }, 2s);  // drains what was in flight, then sees the drop
  EXPECT_TRUE(a.closed());
  WsClient a2, b2;
  uint16_t la2 = 0, lb2 = 0;
  auto wa = join_retrying(a2, nodes_[1]->port(), "alice", "phoenix", la2, 5s);
  auto wb = join_retrying(b2, nodes_[1]->port(), "bob", "phoenix", lb2, 5s);
  ASSERT_TRUE(wa);
  ASSERT_TRUE(wb);
  EXPECT_EQ(la2, nodes_[1]->port());
  EXPECT_EQ(lb2, nodes_[1]->port());
  EXPECT_TRUE(sees(a2, (*wb)["id"]));
  const auto back = std::chrono::steady_clock::now() - killed;
  EXPECT_LT(back, 5s);
  std::printf("back in the room after %.2f s\n", std::chrono::duration<double>(back).count());
}

TEST_F(ClusterTest, RedisRestartLosesNoRoomAndCrashesNothing) {
  WsClient a, b;
  uint16_t la = 0, lb = 0;
  auto wa = join_following(a, nodes_[0]->port(), "alice", "steady", la);
  ASSERT_TRUE(wa);
  ASSERT_TRUE(join_following(b, nodes_[1]->port(), "bob", "steady", lb));
  redis_->stop();
  std::this_thread::sleep_for(1500ms);
  // Degraded, not dead: both nodes answer, the room goes on.
  for (auto& n : nodes_) {
    auto h = json::parse(http_get(n->port(), "/healthz").body);
    EXPECT_EQ(h["status"], "degraded");
  }
  EXPECT_TRUE(sees(b, (*wa)["id"]));
  redis_->start();  // empty: no persistence
  std::this_thread::sleep_for(2000ms);
  for (auto& n : nodes_) EXPECT_EQ(json::parse(http_get(n->port(), "/healthz").body)["status"], "ok");
  EXPECT_EQ(redis_get(redis_->port(), "embody:room:steady"), "node-a");
  EXPECT_TRUE(sees(a, (*wa)["id"]));
  // New users of the room still find it.
  WsClient c;
  uint16_t lc = 0;
  auto wc = join_following(c, nodes_[1]->port(), "carol", "steady", lc);
  ASSERT_TRUE(wc);
  EXPECT_EQ(lc, nodes_[0]->port());
  EXPECT_EQ((*wc)["peers"].size(), 2u);
}

}  // namespace
}  // namespace embody::test
