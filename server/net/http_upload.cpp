#include "net/http_upload.hpp"

#include "net/static_files.hpp"
#include "session/jwt.hpp"

namespace embody::server {

namespace http = boost::beast::http;

bool is_upload(const UploadHeader& h) {
  const std::string_view target = h.target();
  return h.method() == http::verb::post && target.substr(0, target.find('?')) == "/api/avatars";
}

std::string query_param(std::string_view target, std::string_view key) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return "";
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const size_t amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    const size_t eq = pair.find('=');
    if (pair.substr(0, eq) == key && eq != std::string_view::npos) {
      std::string value(pair.substr(eq + 1));
      for (char& c : value)
        if (c == '+') c = ' ';
      return percent_decode(value).value_or("");
    }
    if (amp == std::string_view::npos) break;
    rest = rest.substr(amp + 1);
  }
  return "";
}

std::optional<UploadReply> check_upload_token(const UploadHeader& h, const std::string& secret, AvatarUploads& uploads,
                                              int64_t now) {
  if (secret.empty()) return std::nullopt;
  std::string token;
  const std::string_view auth = h[http::field::authorization];
  if (auth.substr(0, 7) == "Bearer ") token = std::string(auth.substr(7));
  if (token.empty()) token = query_param(h.target(), "token");
  if (token.empty())
    return uploads.refuse(401, "unauthorized", "this server needs a token to upload: send Authorization: Bearer <token>");
  auto claims = verify_token(token, secret, now);
  if (!claims) return uploads.refuse(401, "unauthorized", "the token was refused: " + claims.error().message);
  if (!claims->upload) return uploads.refuse(403, "forbidden", "the token does not allow uploading (its claims lack \"upload\": true)");
  return std::nullopt;
}

}  // namespace embody::server
