// The plain HTTP side of the port: the web client, the avatar catalog and files, health, metrics.
#pragma once

#include <boost/beast/http.hpp>

#include "server_state.hpp"

namespace embody::server {

using HttpRequest = boost::beast::http::request<boost::beast::http::string_body>;
using HttpResponse = boost::beast::http::response<boost::beast::http::string_body>;
using FileResponse = boost::beast::http::response<boost::beast::http::file_body>;

// Either a small in-memory response or a file streamed from disk.
struct Routed {
  std::optional<HttpResponse> text;
  std::optional<FileResponse> file;
};

Routed route_http(const HttpRequest& req, ServerState& state);

}  // namespace embody::server
