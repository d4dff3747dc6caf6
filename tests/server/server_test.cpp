// Integration tests: a real embody-server process, real WebSocket clients over loopback.
#include <gtest/gtest.h>

#include <fstream>

#include <cmath>
#include <nlohmann/json.hpp>

#include <embody/avatar/gltf_loader.hpp>
#include <embody/protocol/message_json.hpp>
#include <embody/protocol/pose_frame.hpp>
#include "server_process.hpp"
#include "shutdown_expectations.hpp"
#include "snapshot_fk.hpp"
#include <embody/protocol/snapshot_frame.hpp>
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

std::string hello(const std::string& name, const std::string& room, const std::string& avatar = "embody_mixamo_t") {
  return json{{"type", "hello"}, {"protocol", 1}, {"name", name}, {"room", room}, {"avatar", avatar}}.dump();
}

protocol::PoseFrame standing_pose(uint16_t seq, protocol::Vec3 right_hand) {
  protocol::PoseFrame p;
  p.flags = protocol::pose_head_valid | protocol::pose_left_valid | protocol::pose_right_valid;
  p.seq = seq;
  p.head.position = {0.0f, 1.62f, 0.0f};
  p.left.position = {-0.25f, 1.0f, -0.2f};
  p.right.position = right_hand;
  return p;
}

// Joins `room` and returns the welcome.
json join(WsClient& c, uint16_t port, const std::string& name, const std::string& room) {
  c.connect(port);
  c.send_text(hello(name, room));
  auto w = c.read_type("welcome");
  if (!w) throw std::runtime_error("no welcome for " + name);
  return json::parse(*w);
}

std::optional<protocol::Snapshot> next_snapshot(WsClient& c, std::chrono::milliseconds timeout = 2s) {
  auto m = c.read_until([](const WsMessage& m) { return m.binary; }, timeout);
  if (!m) return std::nullopt;
  auto s = protocol::decode_snapshot(m->bytes());
  if (!s) return std::nullopt;
  return *s;
}

const protocol::SnapshotEntry* entry_for(const protocol::Snapshot& s, uint32_t id) {
  for (const auto& e : s.entries)
    if (e.id == id) return &e;
  return nullptr;
}

// The error a client gets after sending `text` (after hello when `after_hello`).
json error_after(uint16_t port, const std::string& text, bool after_hello = false) {
  WsClient c;
  c.connect(port);
  if (after_hello) {
    c.send_text(hello("probe", "errors"));
    if (!c.read_type("welcome")) return json{{"code", "no welcome"}};
  }
  c.send_text(text);
  auto e = c.read_type("error");
  return e ? json::parse(*e) : json{{"code", "none"}};
}

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = new ServerProcess({"--hello-timeout-ms", "1500", "--max-users-per-room", "3"});
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  uint16_t port() const { return server_->port(); }
  static ServerProcess* server_;
};
ServerProcess* ServerTest::server_ = nullptr;

TEST_F(ServerTest, HttpEndpoints) {
  auto health = http_get(port(), "/healthz");
  EXPECT_EQ(health.status, 200);
  EXPECT_EQ(json::parse(health.body)["status"], "ok");

  auto catalog = http_get(port(), "/api/avatars");
  ASSERT_EQ(catalog.status, 200);
  auto avatars = json::parse(catalog.body);
  ASSERT_GE(avatars.size(), 2u);
  for (const auto& a : avatars) {
    EXPECT_TRUE(a["bones"].contains("hips"));
    EXPECT_TRUE(a["bones"].contains("rightHand"));
    // The finger rig the clients pose hands with: the generated mannequins have five fingers a
    // hand (the bundled knight has mittens: none), each joint one of the avatar's nodes with a
    // unit curl axis; the base joint spreads too.
    const bool mannequin = a["id"].get<std::string>().rfind("embody_", 0) == 0;
    for (const char* side : {"left", "right"}) {
      if (!mannequin && a["fingers"][side].empty()) continue;
      ASSERT_EQ(a["fingers"][side].size(), 5u) << a["id"] << " " << side;
      EXPECT_EQ(a["fingers"][side][0]["finger"], "thumb");
      for (const auto& f : a["fingers"][side]) {
        ASSERT_GE(f["joints"].size(), 1u);
        EXPECT_TRUE(f["joints"][0].contains("spread_axis"));
        for (const auto& j : f["joints"]) {
          const auto& ax = j["curl_axis"];
          EXPECT_NEAR(std::hypot(ax[0].get<double>(), ax[1].get<double>(), ax[2].get<double>()), 1.0, 1e-3);
          EXPECT_GT(j["max_curl"].get<double>(), 0.0);
          EXPECT_LE(j["open"].get<double>(), 0.0);
        }
      }
    }
    auto model = http_get(port(), a["url"]);
    EXPECT_EQ(model.status, 200) << a["url"];
    EXPECT_EQ(model.body.substr(0, 4), "glTF");
  }
  auto metrics = http_get(port(), "/metrics");
  EXPECT_EQ(metrics.status, 200);
  EXPECT_NE(metrics.body.find("embody_tick_duration_seconds_bucket"), std::string::npos);
  EXPECT_NE(metrics.body.find("process_cpu_seconds_total"), std::string::npos);

  EXPECT_EQ(http_get(port(), "/avatars/no_such_avatar").status, 404);
  EXPECT_EQ(http_get(port(), "/../../etc/passwd").status, 404);
  EXPECT_EQ(http_get(port(), "/%2e%2e/%2e%2e/etc/passwd").status, 404);
  EXPECT_EQ(http_get(port(), "/avatars/embody_mixamo_t/../../../etc/passwd").status, 404);
}

TEST_F(ServerTest, TwoUsersSeeBothAvatarsAndTheHandLandsWhereItWasSent) {
  WsClient a, b;
  auto wa = join(a, port(), "alice", "hands");
  auto wb = join(b, port(), "bob", "hands");
  const uint32_t ida = wa["id"], idb = wb["id"];
  EXPECT_NE(ida, idb);
  EXPECT_EQ(wb["peers"].size(), 1u);
  EXPECT_EQ(wb["peers"][0]["id"], ida);
  auto joined = a.read_type("peer_joined");
  ASSERT_TRUE(joined);
  EXPECT_EQ(json::parse(*joined)["peer"]["id"], idb);

  // Alice reaches forward and to her right, well within reach.
  const protocol::Vec3 target{0.22f, 1.25f, -0.35f};
  for (uint16_t seq = 1; seq <= 30; ++seq) {
    auto frame = protocol::encode_pose(standing_pose(seq, target));
    a.send_binary(frame);
    std::this_thread::sleep_for(10ms);
  }
  // Both receive snapshots with both avatars; wait until Bob's shows Alice's last pose solved.
  std::optional<protocol::Snapshot> snap;
  const protocol::SnapshotEntry* ea = nullptr;
  for (int i = 0; i < 100; ++i) {
    snap = next_snapshot(b);
    ASSERT_TRUE(snap);
    ea = entry_for(*snap, ida);
    if (ea && ea->ack_seq == 30) break;
  }
  ASSERT_TRUE(ea);
  EXPECT_EQ(ea->ack_seq, 30);
  EXPECT_TRUE(entry_for(*snap, idb));
  auto sa = next_snapshot(a);
  ASSERT_TRUE(sa);
  EXPECT_TRUE(entry_for(*sa, ida));
  EXPECT_TRUE(entry_for(*sa, idb));

  // Pose the avatar from the catalog's bone map, as a client would, and find the right hand.
  auto catalog = json::parse(http_get(port(), "/api/avatars").body);
  json entry;
  for (const auto& c : catalog)
    if (c["id"] == "embody_mixamo_t") entry = c;
  ASSERT_FALSE(entry.is_null());
  HumanoidMap map;
  for (auto& [slot, v] : entry["bones"].items())
    if (auto s = slot_from_name(slot)) map.nodes[index(*s)] = v["node"];
  Skeleton sk = load_skeleton((source_dir() / "assets" / "avatars" / "embody_mixamo_t.glb").string());
  auto world = snapshot_world(sk, map, *ea);
  vec3 hand = vec3(world[map.node(Slot::rightHand)][3]);
  const float err = glm::distance(hand, vec3(target.x, target.y, target.z));
  EXPECT_LT(err, 0.02f) << "hand at " << hand.x << ", " << hand.y << ", " << hand.z;
}

TEST_F(ServerTest, RoomsAreIsolated) {
  WsClient a, b;
  auto wa = join(a, port(), "a", "room-one");
  auto wb = join(b, port(), "b", "room-two");
  EXPECT_TRUE(wb["peers"].empty());
  for (int i = 0; i < 10; ++i) {
    auto s = next_snapshot(b);
    ASSERT_TRUE(s);
    ASSERT_EQ(s->entries.size(), 1u);
    EXPECT_EQ(s->entries[0].id, static_cast<uint32_t>(wb["id"]));
  }
}

TEST_F(ServerTest, LeavingIsAnnounced) {
  WsClient a;
  join(a, port(), "stayer", "leave-room");
  uint32_t idb;
  {
    WsClient b;
    idb = join(b, port(), "leaver", "leave-room")["id"];
    b.send_text(R"({"type":"bye"})");
  }
  auto left = a.read_type("peer_left");
  ASSERT_TRUE(left);
  EXPECT_EQ(json::parse(*left)["id"], idb);
}

TEST_F(ServerTest, SetAvatarAndPing) {
  WsClient a, b;
  uint32_t ida = join(a, port(), "a", "avatar-room")["id"];
  join(b, port(), "b", "avatar-room");
  a.send_text(R"({"type":"set_avatar","avatar":"embody_blender_a"})");
  auto change = b.read_type("peer_avatar");
  ASSERT_TRUE(change);
  EXPECT_EQ(json::parse(*change)["id"], ida);
  EXPECT_EQ(json::parse(*change)["avatar"], "embody_blender_a");
  a.send_text(R"({"type":"ping","t":123.5})");
  auto pong = a.read_type("pong");
  ASSERT_TRUE(pong);
  EXPECT_EQ(json::parse(*pong)["t"], 123.5);
}

// A hello that names no avatar wears the default of assets/avatars/avatars.json (a bundled
// character, not a mannequin), and the catalog says which one that is.
TEST_F(ServerTest, AHelloWithoutAnAvatarWearsTheDefault) {
  std::ifstream meta_file(source_dir() / "assets" / "avatars" / "avatars.json");
  const json meta = json::parse(meta_file);
  std::string wanted;
  for (const auto& [id, m] : meta.items())
    if (m.value("default", false)) wanted = id;
  ASSERT_FALSE(wanted.empty());
  std::vector<std::string> defaults;
  for (const auto& c : json::parse(http_get(port(), "/api/avatars").body))
    if (c.value("default", false)) defaults.push_back(c["id"]);
  EXPECT_EQ(defaults, std::vector<std::string>{wanted});

  WsClient a, b;
  a.connect(port());
  a.send_text(hello("plain", "default-room", ""));  // "": the server's default
  ASSERT_TRUE(a.read_type("welcome"));
  const json wb = join(b, port(), "b", "default-room");
  ASSERT_EQ(wb["peers"].size(), 1u);
  EXPECT_EQ(wb["peers"][0]["avatar"], wanted);
}

// Every error the server can give, provoked once, while a bystander keeps getting snapshots.
TEST_F(ServerTest, EveryErrorCodeWhileOthersAreServed) {
  WsClient bystander;
  uint32_t id = join(bystander, port(), "bystander", "calm")["id"];
  auto before = next_snapshot(bystander);
  ASSERT_TRUE(before);

  auto pose = protocol::encode_pose(standing_pose(1, {0.2f, 1.2f, -0.3f}));
  std::vector<uint8_t> bad_kind(pose.begin(), pose.end());
  bad_kind[0] = 7;
  std::vector<uint8_t> short_frame(pose.begin(), pose.begin() + 50);
  auto nan_pose = standing_pose(2, {0.2f, 1.2f, -0.3f});
  nan_pose.head.position.y = std::nanf("");
  auto nan_frame = protocol::encode_pose(nan_pose);

  struct Case {
    std::string code;
    std::function<json()> provoke;
  };
  const std::vector<Case> cases = {
      {"bad_json", [&] { return error_after(port(), "{not json"); }},
      {"json_too_deep", [&] { return error_after(port(), "[[[[[[[[[[[[1]]]]]]]]]]]]"); }},
      {"json_too_large", [&] { return error_after(port(), R"({"type":"ping","pad":")" + std::string(3000, 'x') + "\"}"); }},
      {"not_an_object", [&] { return error_after(port(), "[1,2]"); }},
      {"unknown_type", [&] { return error_after(port(), R"({"type":"dance"})"); }},
      {"missing_field", [&] { return error_after(port(), R"({"type":"hello","protocol":1,"name":"x","avatar":"embody_mixamo_t"})"); }},
      {"bad_field", [&] { return error_after(port(), R"({"type":"hello","protocol":1,"name":5,"room":"r","avatar":"a"})"); }},
      {"protocol_version", [&] { return error_after(port(), R"({"type":"hello","protocol":2,"name":"x","room":"r","avatar":"a"})"); }},
      {"hello_required", [&] { return error_after(port(), R"({"type":"join","room":"r"})"); }},
      {"already_joined", [&] { return error_after(port(), hello("again", "errors"), true); }},
      {"name_too_long", [&] { return error_after(port(), hello(std::string(100, 'n'), "r")); }},
      {"bad_room_name", [&] { return error_after(port(), hello("x", "no spaces/here")); }},
      {"unknown_avatar", [&] { return error_after(port(), hello("x", "r", "no_such_avatar")); }},
      {"frame_too_large", [&] {
         WsClient c;
         c.connect(port());
         c.send_binary(std::vector<uint8_t>(5000, 1));
         auto e = c.read_type("error");
         return e ? json::parse(*e) : json{};
       }},
      {"bad_frame_kind", [&] {
         WsClient c;
         join(c, port(), "k", "errors");
         c.send_binary(bad_kind);
         auto e = c.read_type("error");
         return e ? json::parse(*e) : json{};
       }},
      {"bad_frame_size", [&] {
         WsClient c;
         join(c, port(), "s", "errors");
         c.send_binary(short_frame);
         auto e = c.read_type("error");
         return e ? json::parse(*e) : json{};
       }},
      {"pose_invalid", [&] {
         WsClient c;
         join(c, port(), "n", "errors");
         c.send_binary(nan_frame);
         auto e = c.read_type("error");
         return e ? json::parse(*e) : json{};
       }},
      {"pose_rate", [&] {
         WsClient c;
         join(c, port(), "r", "errors");
         for (int i = 0; i < 200; ++i) c.send_binary(pose);
         auto e = c.read_type("error");
         return e ? json::parse(*e) : json{};
       }},
      {"room_full", [&] {
         WsClient c1, c2, c3, c4;
         join(c1, port(), "1", "full");
         join(c2, port(), "2", "full");
         join(c3, port(), "3", "full");
         c4.connect(port());
         c4.send_text(hello("4", "full"));
         auto e = c4.read_type("error");
         return e ? json::parse(*e) : json{};
       }},
      {"hello_timeout", [&] {
         WsClient c;
         c.connect(port());
         auto e = c.read_type("error", 4s);
         return e ? json::parse(*e) : json{};
       }},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.code);
    json e = c.provoke();
    EXPECT_EQ(e.value("code", ""), c.code) << e.dump();
    EXPECT_FALSE(e.value("message", "").empty());
    // The bystander is still served, promptly.
    auto s = next_snapshot(bystander, 1s);
    ASSERT_TRUE(s) << "bystander starved after " << c.code;
    EXPECT_TRUE(entry_for(*s, id));
  }
  auto metrics = http_get(port(), "/metrics").body;
  EXPECT_NE(metrics.find("embody_errors_total{code=\"bad_json\"}"), std::string::npos);
}

TEST_F(ServerTest, FatalErrorClosesWithItsCode) {
  WsClient c;
  c.connect(port());
  c.send_text(R"({"type":"hello","protocol":2,"name":"x","room":"r","avatar":"a"})");
  auto e = c.read_type("error");
  ASSERT_TRUE(e);
  EXPECT_TRUE(json::parse(*e)["fatal"].get<bool>());
  EXPECT_FALSE(c.read(2s));
  EXPECT_TRUE(c.closed());
  EXPECT_EQ(c.close_code(), protocol::close_code::upgrade_required);
}

// Limits that need their own server.
TEST(ServerLimitsTest, TooManyRoomsAndConnections) {
  ServerProcess server({"--max-rooms", "1", "--max-connections", "2"});
  WsClient a, b, c;
  join(a, server.port(), "a", "only-room");
  b.connect(server.port());
  b.send_text(hello("b", "second-room"));
  auto e = b.read_type("error");
  ASSERT_TRUE(e);
  EXPECT_EQ(json::parse(*e)["code"], "too_many_rooms");
  c.connect(server.port());
  auto f = c.read_type("error");
  ASSERT_TRUE(f);
  EXPECT_EQ(json::parse(*f)["code"], "too_many_connections");
}

TEST(ServerShutdownTest, SigtermClosesEveryoneWith1001AndExitsZero) {
  ServerProcess server;
  std::vector<std::unique_ptr<WsClient>> clients;
  // Several users a room: each one's leaving is announced to the others while they are being
  // closed, and no such peer_left may come between a client's server_shutdown error and its close.
  for (int i = 0; i < 12; ++i) {
    clients.push_back(std::make_unique<WsClient>());
    join(*clients.back(), server.port(), "u" + std::to_string(i), i % 2 ? "odd" : "even");
  }
  std::thread killer([&] { EXPECT_EQ(server.terminate(), 0) << server.log(); });
  for (auto& c : clients) expect_shutdown_then_close_1001(*c);
  killer.join();
}

}  // namespace
}  // namespace embody::test
