#include "session/jwt.hpp"

#include <gtest/gtest.h>

#include "net/origin_check.hpp"

namespace embody::server {
namespace {

using protocol::protocol_error;

constexpr int64_t kNow = 1'800'000'000;


TEST(JwtTest, ValidTokenGivesItsClaims) {
  auto token = sign_token(R"({"sub":"ada","rooms":["lab","lobby"],"exp":1800000100})", "s3cret");
  auto claims = verify_token(token, "s3cret", kNow);
  ASSERT_TRUE(claims) << claims.error().message;
  EXPECT_EQ(claims->subject, "ada");
  EXPECT_TRUE(claims->allows("lab"));
  EXPECT_FALSE(claims->allows("attic"));
  auto any = verify_token(sign_token(R"({"sub":"x","rooms":["*"],"exp":1800000100})", "k"), "k", kNow);
  ASSERT_TRUE(any);
  EXPECT_TRUE(any->allows("anything"));
}

TEST(JwtTest, EachFailureHasItsOwnCode) {
  const std::string payload = R"({"sub":"ada","rooms":["*"],"exp":1800000100})";
  auto code = [](const protocol::Result<TokenClaims>& r) { return r ? protocol_error::internal : r.error().code; };
  EXPECT_EQ(code(verify_token(sign_token(payload, "other"), "s3cret", kNow)), protocol_error::token_bad_signature);
  EXPECT_EQ(code(verify_token(sign_token(R"({"sub":"a","rooms":["*"],"exp":1799999999})", "s3cret"), "s3cret", kNow)),
            protocol_error::token_expired);
  EXPECT_EQ(code(verify_token("not-a-token", "s3cret", kNow)), protocol_error::token_malformed);
  EXPECT_EQ(code(verify_token("a.b", "s3cret", kNow)), protocol_error::token_malformed);
  EXPECT_EQ(code(verify_token("@@@.@@@.@@@", "s3cret", kNow)), protocol_error::token_malformed);
  const std::string none = base64url_encode(R"({"alg":"none","typ":"JWT"})") + "." + base64url_encode(payload) + ".";
  EXPECT_EQ(code(verify_token(none, "s3cret", kNow)), protocol_error::token_alg_none);
  const std::string rs = base64url_encode(R"({"alg":"RS256"})") + "." + base64url_encode(payload) + ".c2ln";
  EXPECT_EQ(code(verify_token(rs, "s3cret", kNow)), protocol_error::token_alg_none);
  EXPECT_EQ(code(verify_token(sign_token(R"({"rooms":["*"],"exp":1800000100})", "s3cret"), "s3cret", kNow)),
            protocol_error::token_malformed);
  // A signature that is right for another payload does not carry over.
  auto good = sign_token(payload, "s3cret");
  auto forged = base64url_encode(R"({"alg":"HS256","typ":"JWT"})") + "." +
                base64url_encode(R"({"sub":"root","rooms":["*"],"exp":1900000000})") + good.substr(good.rfind('.'));
  EXPECT_EQ(code(verify_token(forged, "s3cret", kNow)), protocol_error::token_bad_signature);
}

TEST(OriginTest, ExactMatchesFromTheList) {
  EXPECT_TRUE(origin_allowed("", "https://anything.example"));
  EXPECT_TRUE(origin_allowed("https://a.example, https://b.example", "https://b.example"));
  EXPECT_FALSE(origin_allowed("https://a.example", "https://a.example.evil.example"));
  EXPECT_FALSE(origin_allowed("https://a.example", "http://a.example"));
  EXPECT_TRUE(origin_allowed("https://a.example", ""));  // not a browser
}

}  // namespace
}  // namespace embody::server
