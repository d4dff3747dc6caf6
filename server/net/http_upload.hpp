// The HTTP rules of POST /api/avatars that need no socket: which requests are uploads, who may
// upload (with --auth-secret: a token whose claims say "upload": true, as `Authorization: Bearer
// <token>` or `?token=`), and the display name asked for (`?name=`).
#pragma once

#include <boost/beast/http.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "avatars/avatar_uploads.hpp"

namespace embody::server {

using UploadHeader = boost::beast::http::request_header<>;

bool is_upload(const UploadHeader& h);

// nullopt: allowed; else the refusal (401 unauthorized, 403 forbidden), counted.
std::optional<UploadReply> check_upload_token(const UploadHeader& h, const std::string& secret, AvatarUploads& uploads,
                                              int64_t now);

// A query parameter of the target, percent-decoded ('+' a space); empty when absent or undecodable.
std::string query_param(std::string_view target, std::string_view key);

}  // namespace embody::server
