// Tokens and origins against a real server.
#include <gtest/gtest.h>

#include <ctime>
#include <nlohmann/json.hpp>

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

}  // namespace
}  // namespace embody::test
