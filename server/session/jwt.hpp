// Verification of the JSON Web Tokens a hello carries when the server has --auth-secret:
// HS256 only (HMAC-SHA256 via OpenSSL), with the claims Embody uses: `sub` (the user name),
// `rooms` (room names the user may join, "*" for any), `exp` (seconds since 1970) and, optional,
// `upload` (true: the holder may upload avatars) and `speak` (false: the holder's voice is not
// relayed; it still hears the others).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <embody/protocol/protocol_error.hpp>

namespace embody::server {

struct TokenClaims {
  std::string subject;              // `sub`: the name the user is shown with
  std::vector<std::string> rooms;   // `rooms`
  int64_t expires = 0;              // `exp`
  bool upload = false;              // `upload`: may POST /api/avatars
  bool speak = true;                // `speak`: may send voice frames (PROTOCOL.md 4.5)

  bool allows(std::string_view room) const;
};

// Checks, in order: three base64url parts and JSON (token_malformed), `alg` (token_alg_none for
// "none" or anything but HS256), the signature (token_bad_signature, compared in constant time),
// `exp`/`nbf` against `now` (token_expired), the claims' types (token_malformed).
protocol::Result<TokenClaims> verify_token(std::string_view token, std::string_view secret, int64_t now);

// RFC 4648 base64url without padding, as JWT parts are written.
std::string base64url_encode(std::string_view in);

// HS256-signs `payload_json` (for tests and for operators minting tokens).
std::string sign_token(std::string_view payload_json, std::string_view secret);

}  // namespace embody::server
