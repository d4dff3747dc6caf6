#include "session/jwt.hpp"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>

#include <nlohmann/json.hpp>
#include <optional>

namespace embody::server {

using protocol::make_error;
using protocol::protocol_error;

namespace {

constexpr std::string_view kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";

std::optional<std::string> base64url_decode(std::string_view in) {
  std::string out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : in) {
    auto pos = kAlphabet.find(c);
    if (pos == std::string_view::npos) return std::nullopt;
    acc = (acc << 6) | static_cast<uint32_t>(pos);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xff));
    }
  }
  if (in.size() % 4 == 1) return std::nullopt;
  return out;
}


std::string hmac_sha256(std::string_view key, std::string_view data) {
  unsigned char mac[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()), reinterpret_cast<const unsigned char*>(data.data()),
       data.size(), mac, &len);
  return std::string(reinterpret_cast<char*>(mac), len);
}

}  // namespace

std::string base64url_encode(std::string_view in) {
  std::string out;
  uint32_t acc = 0;
  int bits = 0;
  for (unsigned char c : in) {
    acc = (acc << 8) | c;
    bits += 8;
    while (bits >= 6) {
      bits -= 6;
      out.push_back(kAlphabet[(acc >> bits) & 0x3f]);
    }
  }
  if (bits > 0) out.push_back(kAlphabet[(acc << (6 - bits)) & 0x3f]);
  return out;
}

bool TokenClaims::allows(std::string_view room) const {
  for (const auto& r : rooms)
    if (r == "*" || r == room) return true;
  return false;
}

protocol::Result<TokenClaims> verify_token(std::string_view token, std::string_view secret, int64_t now) {
  const auto d1 = token.find('.');
  const auto d2 = d1 == std::string_view::npos ? d1 : token.find('.', d1 + 1);
  if (d2 == std::string_view::npos || token.find('.', d2 + 1) != std::string_view::npos)
    return make_error(protocol_error::token_malformed, "hello.token: not three dot-separated parts");
  auto header_text = base64url_decode(token.substr(0, d1));
  auto payload_text = base64url_decode(token.substr(d1 + 1, d2 - d1 - 1));
  auto signature = base64url_decode(token.substr(d2 + 1));
  if (!header_text || !payload_text || !signature)
    return make_error(protocol_error::token_malformed, "hello.token: not base64url");
  auto header = nlohmann::json::parse(*header_text, nullptr, false);
  auto payload = nlohmann::json::parse(*payload_text, nullptr, false);
  if (!header.is_object() || !payload.is_object())
    return make_error(protocol_error::token_malformed, "hello.token: header or payload is not a JSON object");
  if (!header.contains("alg") || !header["alg"].is_string())
    return make_error(protocol_error::token_malformed, "hello.token: header has no alg");
  const std::string alg = header["alg"];
  if (alg != "HS256")
    return make_error(protocol_error::token_alg_none, alg == "none" ? "hello.token: alg none (an unsigned token) is refused; only HS256 is accepted"
                                  : "hello.token: the header's alg is refused; only HS256 is accepted");
  const std::string expected = hmac_sha256(secret, token.substr(0, d2));
  if (signature->size() != expected.size() || CRYPTO_memcmp(signature->data(), expected.data(), expected.size()) != 0)
    return make_error(protocol_error::token_bad_signature, "hello.token: the signature does not verify");
  TokenClaims claims;
  if (!payload.contains("exp") || !payload["exp"].is_number())
    return make_error(protocol_error::token_malformed, "hello.token: claim exp (a number) is missing");
  claims.expires = payload["exp"].get<int64_t>();
  if (claims.expires <= now)
    return make_error(protocol_error::token_expired, "hello.token: expired at " + std::to_string(claims.expires));
  if (payload.contains("nbf") && payload["nbf"].is_number() && payload["nbf"].get<int64_t>() > now)
    return make_error(protocol_error::token_expired, "hello.token: not valid before " + std::to_string(payload["nbf"].get<int64_t>()));
  if (!payload.contains("sub") || !payload["sub"].is_string())
    return make_error(protocol_error::token_malformed, "hello.token: claim sub (a string) is missing");
  claims.subject = payload["sub"];
  if (!payload.contains("rooms") || !payload["rooms"].is_array())
    return make_error(protocol_error::token_malformed, "hello.token: claim rooms (an array) is missing");
  for (const auto& r : payload["rooms"]) {
    if (!r.is_string()) return make_error(protocol_error::token_malformed, "hello.token: rooms holds a non-string");
    claims.rooms.push_back(r);
  }
  if (payload.contains("upload")) {
    if (!payload["upload"].is_boolean()) return make_error(protocol_error::token_malformed, "hello.token: claim upload is not true or false");
    claims.upload = payload["upload"].get<bool>();
  }
  if (payload.contains("speak")) {
    if (!payload["speak"].is_boolean()) return make_error(protocol_error::token_malformed, "hello.token: claim speak is not true or false");
    claims.speak = payload["speak"].get<bool>();
  }
  return claims;
}

std::string sign_token(std::string_view payload_json, std::string_view secret) {
  const std::string signing_input = base64url_encode(R"({"alg":"HS256","typ":"JWT"})") + "." + base64url_encode(payload_json);
  return signing_input + "." + base64url_encode(hmac_sha256(secret, signing_input));
}

}  // namespace embody::server
