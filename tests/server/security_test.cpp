// Tokens, origins and the per-address limits against a real server.
#include <gtest/gtest.h>

#include <ctime>
#include <nlohmann/json.hpp>
#include <vector>

#include "client_helpers.hpp"
#include "session/jwt.hpp"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;

std::string hello_with(const std::optional<std::string>& token, const std::string& room = "lab") {
  json j = {{"type", "hello"}, {"protocol", 1}, {"name", "claimed-name"}, {"room", room}, {"avatar", "embody_mixamo_t"}};
  if (token) j["token"] = *token;
  return j.dump();
}

std::string token(const std::string& secret, int64_t exp_offset, const std::string& rooms = R"(["lab"])") {
  return server::sign_token(R"({"sub":"ada","rooms":)" + rooms + R"(,"exp":)" +
                                std::to_string(std::time(nullptr) + exp_offset) + "}",
                            secret);
}

class SecurityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = new ServerProcess({"--auth-secret", "s3cret", "--allowed-origins", "http://good.example"});
  }
  static void TearDownTestSuite() { delete server_; }
  static ServerProcess* server_;

  json reply_to(const std::string& hello) {
    WsClient c;
    c.connect(server_->port());
    c.send_text(hello);
    auto m = c.read_until([](const WsMessage& m) { return !m.binary; });
    return m ? json::parse(m->data) : json{};
  }
};
ServerProcess* SecurityTest::server_ = nullptr;

TEST_F(SecurityTest, EveryTokenFailureHasItsCode) {
  EXPECT_EQ(reply_to(hello_with(std::nullopt))["code"], "token_missing");
  EXPECT_EQ(reply_to(hello_with("garbage"))["code"], "token_malformed");
  EXPECT_EQ(reply_to(hello_with(token("wrong", 600)))["code"], "token_bad_signature");
  EXPECT_EQ(reply_to(hello_with(token("s3cret", -10)))["code"], "token_expired");
  EXPECT_EQ(reply_to(hello_with(token("s3cret", 600), "attic"))["code"], "room_forbidden");
  const std::string none = "eyJhbGciOiJub25lIn0.eyJzdWIiOiJhZGEiLCJyb29tcyI6WyIqIl0sImV4cCI6OTk5OTk5OTk5OX0.";
  EXPECT_EQ(reply_to(hello_with(none))["code"], "token_alg_none");
}

TEST_F(SecurityTest, AValidTokenNamesTheUser) {
  WsClient a, b;
  a.connect(server_->port());
  a.send_text(hello_with(token("s3cret", 600)));
  ASSERT_TRUE(a.read_type("welcome"));
  b.connect(server_->port());
  b.send_text(hello_with(token("s3cret", 600)));
  auto w = b.read_type("welcome");
  ASSERT_TRUE(w);
  EXPECT_EQ(json::parse(*w)["peers"][0]["name"], "ada");  // the token's sub, not hello.name
  b.send_text(R"({"type":"join","room":"attic"})");
  auto e = b.read_type("error");
  ASSERT_TRUE(e);
  EXPECT_EQ(json::parse(*e)["code"], "room_forbidden");
}

TEST_F(SecurityTest, OtherOriginsAreRefusedAtTheUpgrade) {
  WsClient evil;
  EXPECT_THROW(evil.connect(server_->port(), "/ws", "http://evil.example"), std::exception);
  WsClient good;
  EXPECT_NO_THROW(good.connect(server_->port(), "/ws", "http://good.example"));
  auto metrics = http_get(server_->port(), "/metrics").body;
  EXPECT_NE(metrics.find("embody_errors_total{code=\"origin_forbidden\"} 1"), std::string::npos);
}

// --- Per address (issue 26) -------------------------------------------------------------------
// The HTTP cap let go of a connection at its upgrade: one address opened 600 of 600 WebSockets and
// could go on to all of max-connections, or create all of max-rooms. The tests connect from
// 127.0.0.1 and 127.0.0.2 (on Linux, loopback answers all of 127/8): two addresses.

using namespace std::chrono_literals;

// The first text message of `c` (snapshots skipped), as JSON; an empty object when none comes.
json first_text(WsClient& c, std::chrono::milliseconds within = 5s) {
  auto m = c.read_until([](const WsMessage& m) { return !m.binary; }, within);
  return m ? json::parse(m->data) : json::object();
}

// The next welcome or error of `c`; an empty object when neither comes.
json next_reply(WsClient& c) {
  json reply = next_of(c, {"welcome", "error"});
  return reply.is_object() ? reply : json::object();
}

// Says hello from `from` for `room`; the welcome or the error (an empty object: neither came).
json hello_from(WsClient& c, const std::string& from, uint16_t port, const std::string& name, const std::string& room) {
  c.connect_from(from, port);
  c.send_text(hello(name, room));
  return next_reply(c);
}

TEST(AddressLimits, WebSocketsPastTheCapOfOneAddressAreRefusedWhileAnotherAddressConnects) {
  ServerProcess server({"--max-connections-per-ip", "4"});
  std::vector<WsClient> mine(4);
  for (size_t i = 0; i < mine.size(); ++i)
    ASSERT_EQ(hello_from(mine[i], "127.0.0.1", server.port(), "mine" + std::to_string(i), "lab")["type"], "welcome") << i;
  // The fifth from 127.0.0.1 is upgraded, told which limit it passed, and closed (try again later).
  WsClient fifth;
  fifth.connect_from("127.0.0.1", server.port());
  const json e = first_text(fifth);
  EXPECT_EQ(e.value("code", ""), "too_many_connections") << e.dump();
  EXPECT_EQ(e.value("fatal", false), true);
  const std::string message = e.value("message", "");
  EXPECT_NE(message.find("max-connections-per-ip"), std::string::npos) << message;
  EXPECT_NE(message.find("127.0.0.1"), std::string::npos) << message;
  EXPECT_NE(message.find(" 4 "), std::string::npos) << message;
  fifth.read(3s);
  EXPECT_TRUE(fifth.closed());
  EXPECT_EQ(fifth.close_code(), 1013);
  // Another address still connects, and joins the room the four are in.
  WsClient other;
  const json w = hello_from(other, "127.0.0.2", server.port(), "other", "lab");
  ASSERT_EQ(w["type"], "welcome") << w.dump();
  EXPECT_EQ(w["peers"].size(), 4u);
  EXPECT_EQ(metric(server.port(), "embody_connections_refused_total{reason=\"max_connections_per_ip\"}"), 1);
  // Closing one of the four frees its place (once the server has seen the close).
  mine[0].close();
  WsClient again;
  EXPECT_TRUE(eventually(
      [&] {
        again = WsClient();
        return hello_from(again, "127.0.0.1", server.port(), "again", "lab").value("type", "") == "welcome";
      },
      5s));
  // ... and only its place.
  WsClient sixth;
  sixth.connect_from("127.0.0.1", server.port());
  EXPECT_EQ(first_text(sixth).value("code", ""), "too_many_connections");
}

TEST(AddressLimits, TheDefaultCapLetsOneAddressOpenAHundredWebSockets) {
  ServerProcess server;
  std::vector<WsClient> mine(100);
  for (auto& c : mine) c.connect_from("127.0.0.1", server.port());
  WsClient past;
  past.connect_from("127.0.0.1", server.port());
  EXPECT_EQ(first_text(past).value("code", ""), "too_many_connections");
  // The hundred are open and well: the last of them joins.
  mine.back().send_text(hello("last", "lab"));
  EXPECT_TRUE(mine.back().read_type("welcome", 5s));
}

TEST(AddressLimits, OneAddressCreatesAtMostItsRoomsAMinuteAndStillJoinsRoomsThatExist) {
  ServerProcess server({"--max-rooms-per-minute", "3"});
  const uint16_t port = server.port();
  WsClient host;  // a room made from the other address
  ASSERT_EQ(hello_from(host, "127.0.0.2", port, "host", "shared")["type"], "welcome");
  // Three new rooms from 127.0.0.1, each kept by its maker.
  std::vector<WsClient> makers(3);
  for (size_t i = 0; i < makers.size(); ++i)
    ASSERT_EQ(hello_from(makers[i], "127.0.0.1", port, "maker", "new-" + std::to_string(i))["type"], "welcome") << i;
  // A fourth new room within the minute is refused, naming the limit; the session lives on.
  WsClient a;
  json e = hello_from(a, "127.0.0.1", port, "a", "new-3");
  EXPECT_EQ(e.value("code", ""), "room_creation_rate") << e.dump();
  EXPECT_EQ(e.value("fatal", true), false);
  EXPECT_NE(e.value("message", "").find("max-rooms-per-minute"), std::string::npos) << e.dump();
  // A corrected hello into a room that exists is welcome.
  a.send_text(hello("a", "shared"));
  json w = next_reply(a);
  ASSERT_EQ(w["type"], "welcome") << w.dump();
  EXPECT_EQ(w["peers"].size(), 1u);
  // Joins: to a new room refused, to a room that exists (one the same address made) welcome.
  a.send_text(R"({"type":"join","room":"new-4"})");
  EXPECT_EQ(next_reply(a).value("code", ""), "room_creation_rate");
  a.send_text(R"({"type":"join","room":"new-0"})");
  EXPECT_EQ(next_reply(a).value("type", ""), "welcome");
  // Another address still creates rooms (it has made one of its three).
  WsClient b;
  EXPECT_EQ(hello_from(b, "127.0.0.2", port, "b", "b-new")["type"], "welcome");
  EXPECT_EQ(metric(port, "embody_errors_total{code=\"room_creation_rate\"}"), 2);
  EXPECT_EQ(metric(port, "embody_rooms"), 5);  // shared, new-0..2, b-new: new-3 and new-4 were never made
}

}  // namespace
}  // namespace embody::test
