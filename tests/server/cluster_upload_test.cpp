// Uploads in a cluster (issue 16): an avatar uploaded on node A is worn by a user on node B, whom
// the room directory put there; it stays wearable after A is gone; B takes from the shared store
// only bytes that hash to the id asked for. Real nodes, a real redis-server.
#include <gtest/gtest.h>
#include <hiredis/hiredis.h>

#include <ctime>
#include <nlohmann/json.hpp>
#include <sstream>

#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include "client_helpers.hpp"
#include "cluster_helpers.hpp"
#include "redis_process.hpp"
#include "server_process.hpp"
#include "session/jwt.hpp"
#include "test_paths.hpp"
#include "upload_helpers.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

// The value of a counter in a node's /metrics (-1: not there).
double metric(uint16_t port, const std::string& name) {
  std::istringstream lines(http_get(port, "/metrics").body);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind(name + " ", 0) == 0) return std::stod(line.substr(name.size() + 1));
  return -1;
}

// Joins `room` at `port` wearing `avatar`; the welcome, or the error's code as {"code": ...}.
json hello_at(WsClient& c, uint16_t port, const std::string& name, const std::string& room, const std::string& avatar) {
  c.connect(port);
  c.send_text(hello_wearing(name, room, avatar));
  auto m = c.read_until(
      [](const WsMessage& m) {
        if (m.binary) return false;
        auto t = json::parse(m.data, nullptr, false).value("type", "");
        return t == "welcome" || t == "error" || t == "redirect";
      },
      10s);
  if (!m) return json{{"type", "nothing"}};
  return json::parse(m->data);
}

class ClusterUploadTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!redis_available()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
    auto c = corpus_dir();
    if (!c) GTEST_SKIP() << corpus_missing_message();
    corpus_ = *c / "avatars";
    redis_ = std::make_unique<RedisProcess>();
    for (const char* id : {"node-a", "node-b"})
      nodes_.push_back(std::make_unique<ServerProcess>(
          std::vector<std::string>{"--redis", redis_->address(), "--node-id", id, "--lease-ms", "1500"}));
  }
  // The knight uploaded on node A as "Knight": its bytes and A's 201 entry.
  std::pair<std::string, json> knight_uploaded_on_a() {
    std::string glb = read_bytes(corpus_ / "kaykit_knight.glb");
    HttpResult up = upload(a(), glb, "model/gltf-binary", "?name=Knight");
    EXPECT_EQ(up.status, 201u) << up.body;
    return {std::move(glb), json::parse(up.body, nullptr, false)};
  }
  uint16_t a() const { return nodes_[0]->port(); }
  uint16_t b() const { return nodes_[1]->port(); }

  std::filesystem::path corpus_;
  std::unique_ptr<RedisProcess> redis_;
  std::vector<std::unique_ptr<ServerProcess>> nodes_;
};

TEST_F(ClusterUploadTest, AnAvatarUploadedOnOneNodeIsWornOnTheOther) {
  const auto [glb, entry] = knight_uploaded_on_a();
  ASSERT_TRUE(entry.contains("id"));
  const std::string id = entry["id"];
  const auto shared = redis_keys(redis_->port(), "embody:avatar:*");
  EXPECT_NE(std::find(shared.begin(), shared.end(), "embody:avatar:" + id), shared.end());

  // A room new to the cluster, asked of B: B owns it, and has never seen the avatar.
  EXPECT_EQ(http_get(b(), "/avatars/" + id + ".glb").status, 404u);
  WsClient wearer, viewer;
  const json w = hello_at(wearer, b(), "wearer", "on-b", id);
  ASSERT_EQ(w["type"], "welcome") << w.dump() << "\nB's log:\n" << nodes_[1]->log();
  ASSERT_EQ(redis_get(redis_->port(), "embody:room:on-b"), "node-b");
  join(viewer, b(), "viewer", "on-b");
  wearer.send_binary(protocol::encode_pose(standing_pose(1)));
  EXPECT_TRUE(sees_with_bones(viewer, w["id"], 5s));

  // B serves the file (byte for byte) and lists the avatar under its uploader's name.
  HttpResult file = http_get(b(), entry["url"].get<std::string>());
  EXPECT_EQ(file.status, 200u);
  EXPECT_TRUE(file.body == glb) << "B served " << file.body.size() << " bytes of " << glb.size();
  bool listed = false;
  for (const auto& e : json::parse(http_get(b(), "/api/avatars").body))
    if (e["id"] == id) listed = e["name"] == "Knight";
  EXPECT_TRUE(listed);
  EXPECT_EQ(metric(b(), "embody_avatars_fetched_total"), 1);
  EXPECT_EQ(metric(a(), "embody_avatars_uploaded_total"), 1);

  // set_avatar to another of A's uploads works the same way.
  HttpResult vrm = upload(a(), read_bytes(corpus_ / "godette.vrm"));
  ASSERT_EQ(vrm.status, 201u) << vrm.body;
  const std::string vrm_id = json::parse(vrm.body)["id"];
  wearer.send_text(json{{"type", "set_avatar"}, {"avatar", vrm_id}}.dump());
  auto changed = viewer.read_until(
      [&](const WsMessage& m) {
        if (m.binary) return false;
        auto j = json::parse(m.data, nullptr, false);
        return j.value("type", "") == "peer_avatar" && j.value("avatar", "") == vrm_id;
      },
      10s);
  EXPECT_TRUE(changed) << "B's log:\n" << nodes_[1]->log();
  EXPECT_EQ(metric(b(), "embody_avatars_fetched_total"), 2);
}

// A page served by a node that neither took the upload nor hosts the room (a third node, say)
// asks that node for the entry of a peer's avatar: the node fetches it from the store first.
TEST_F(ClusterUploadTest, ANodeAskedForAnUploadsEntryFetchesIt) {
  const auto [glb, entry] = knight_uploaded_on_a();
  ASSERT_TRUE(entry.contains("id"));
  const std::string id = entry["id"];
  HttpResult got = http_get(b(), "/api/avatars/" + id);
  ASSERT_EQ(got.status, 200u) << got.body << "\nB's log:\n" << nodes_[1]->log();
  const json fetched = json::parse(got.body);
  EXPECT_EQ(fetched["id"], id);
  EXPECT_EQ(fetched["name"], "Knight");
  EXPECT_EQ(fetched["bones"], entry["bones"]);
  EXPECT_TRUE(http_get(b(), fetched["url"].get<std::string>()).body == glb);
  EXPECT_EQ(metric(b(), "embody_avatars_fetched_total"), 1);
  HttpResult none = http_get(b(), "/api/avatars/ffffffffffffffffffffffff");
  EXPECT_EQ(none.status, 404u);
  EXPECT_EQ(code_of(none), "unknown_avatar");
}

TEST_F(ClusterUploadTest, AnUploadOutlivesTheNodeThatTookIt) {
  HttpResult up = upload(a(), read_bytes(corpus_ / "godette.vrm"));
  ASSERT_EQ(up.status, 201u) << up.body;
  const std::string id = json::parse(up.body)["id"];
  nodes_[0].reset();  // A stops; its copy under its --data goes with it
  WsClient c;
  const json w = hello_at(c, b(), "late", "after-a", id);
  ASSERT_EQ(w["type"], "welcome") << w.dump() << "\nB's log:\n" << nodes_[1]->log();
  WsClient viewer;
  viewer.connect(b());
  viewer.send_text(hello("viewer", "after-a"));
  auto vw = viewer.read_type("welcome", 5s);
  ASSERT_TRUE(vw);
  const json peers = json::parse(*vw)["peers"];
  ASSERT_EQ(peers.size(), 1u);
  EXPECT_EQ(peers[0]["avatar"], id);
}

TEST_F(ClusterUploadTest, BytesThatDoNotHashToTheirIdAreNotTaken) {
  // Someone with access to Redis puts another file under an id: B must not serve it as that id.
  const std::string glb = read_bytes(corpus_ / "kaykit_knight.glb");
  const std::string forged = "0123456789abcdef01234567";
  redisContext* ctx = redisConnect("127.0.0.1", redis_->port());
  ASSERT_TRUE(ctx && !ctx->err);
  auto* r = static_cast<redisReply*>(redisCommand(ctx, "HSET embody:avatar:%s name forged uploaded_at 1 bytes %b",
                                                  forged.c_str(), glb.data(), glb.size()));
  ASSERT_TRUE(r && r->type == REDIS_REPLY_INTEGER);
  freeReplyObject(r);
  redisFree(ctx);

  WsClient c;
  json e = hello_at(c, b(), "forger", "forged-room", forged);
  EXPECT_EQ(e["type"], "error");
  EXPECT_EQ(e.value("code", ""), "unknown_avatar") << e.dump();
  // An id the store does not have, and a name that is no upload id at all: the same answer.
  for (const std::string id : {"ffffffffffffffffffffffff", "../../etc/passwd"}) {
    WsClient d;
    e = hello_at(d, b(), "guess", "guess-room", id);
    EXPECT_EQ(e.value("code", ""), "unknown_avatar") << id << ": " << e.dump();
  }
  EXPECT_EQ(metric(b(), "embody_avatars_fetched_total"), 0);
  EXPECT_EQ(http_get(b(), "/avatars/" + forged + ".glb").status, 404u);
  // B still serves: a user joins with the default avatar.
  WsClient ok;
  EXPECT_GT(join(ok, b(), "fine", "guess-room"), 0u);
}

// Issue 26: an unknown avatar id in a hello started a fetch from the cluster's store before the
// token was checked, so that anyone could keep a node's fetch slots (and its Redis) busy without
// a token. Now the token comes first, and a session has kMaxAvatarFetches fetches, one at a time.
class ClusterFetchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!redis_available()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
    redis_ = std::make_unique<RedisProcess>();
    node_ = std::make_unique<ServerProcess>(std::vector<std::string>{
        "--redis", redis_->address(), "--node-id", "node-a", "--lease-ms", "1500", "--auth-secret", kSecret});
  }
  static std::string token(const std::string& secret) {
    return server::sign_token(R"({"sub":"ada","rooms":["*"],"exp":)" + std::to_string(std::time(nullptr) + 600) + "}", secret);
  }
  // A hello at the node wearing `avatar` with `token` (empty: none): the welcome or the error
  // (an empty object: neither came).
  json hello_with_token(WsClient& c, const std::string& avatar, const std::string& tok) {
    json h = json::parse(hello_wearing("ada", "fetch-room", avatar));
    if (!tok.empty()) h["token"] = tok;
    c.connect(node_->port());
    c.send_text(h.dump());
    json reply = next_of(c, {"welcome", "error", "redirect"}, 10s);
    return reply.is_object() ? reply : json::object();
  }

  static constexpr const char* kSecret = "s3cret";
  std::unique_ptr<RedisProcess> redis_;
  std::unique_ptr<ServerProcess> node_;
};

TEST_F(ClusterFetchTest, AHelloWithABadTokenGetsTheTokenErrorAndFetchesNothing) {
  const std::string unknown = "0123456789abcdef01234567";  // 24 hex digits: an upload's id, in no store
  struct Case {
    std::string token, code;
  };
  for (const Case& c : std::vector<Case>{{"", "token_missing"},
                                         {"garbage", "token_malformed"},
                                         {token("not-the-secret"), "token_bad_signature"}}) {
    WsClient ws;
    const json e = hello_with_token(ws, unknown, c.token);
    EXPECT_EQ(e.value("code", ""), c.code) << e.dump();
  }
  EXPECT_EQ(metric(node_->port(), "embody_avatar_fetches_total"), 0);
  EXPECT_EQ(node_->log().find("avatar store: " + unknown), std::string::npos) << "the store was asked for " << unknown;
  // With a valid token the same hello asks the store, once, and hears unknown_avatar.
  WsClient ws;
  const json e = hello_with_token(ws, unknown, token(kSecret));
  EXPECT_EQ(e.value("code", ""), "unknown_avatar") << e.dump();
  EXPECT_EQ(metric(node_->port(), "embody_avatar_fetches_total"), 1);
  EXPECT_NE(node_->log().find("avatar store: " + unknown + " not to be had"), std::string::npos);
}

TEST_F(ClusterFetchTest, ASessionFetchesAtMostFourUnknownAvatars) {
  // Five unknown ids, one after the other, in a hello and then set_avatar (within their rates):
  // the first four are asked of the store, the fifth is not; each is unknown_avatar, and the
  // session goes on.
  WsClient ws;
  EXPECT_EQ(hello_with_token(ws, "000000000000000000000000", token(kSecret)).value("code", ""), "unknown_avatar");
  json h = json::parse(hello_wearing("ada", "fetch-room", "embody_mixamo_t"));
  h["token"] = token(kSecret);
  ws.send_text(h.dump());
  ASSERT_EQ(next_of(ws, {"welcome", "error"}, 10s).value("type", ""), "welcome");
  for (int i = 1; i < 5; ++i) {
    const std::string id = "00000000000000000000000" + std::to_string(i);
    ws.send_text(json{{"type", "set_avatar"}, {"avatar", id}}.dump());
    const json e = next_of(ws, {"error"}, 10s);
    EXPECT_EQ(e.is_object() ? e.value("code", "") : "(none)", "unknown_avatar") << i << ": " << e.dump();
    EXPECT_EQ(metric(node_->port(), "embody_avatar_fetches_total"), std::min(i + 1, 4)) << i;
  }
  EXPECT_EQ(node_->log().find("avatar store: 000000000000000000000004"), std::string::npos);
  ws.send_text(R"({"type":"ping","t":1})");
  EXPECT_FALSE(next_of(ws, {"pong"}).is_null());
}

}  // namespace
}  // namespace embody::test
