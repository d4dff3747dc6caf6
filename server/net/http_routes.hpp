// The plain HTTP side of the port: the web client, the avatar catalog and files, health, metrics.
#pragma once

#include <boost/beast/http.hpp>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

namespace embody::server {

class AvatarRegistry;
class AvatarUploads;
struct Metrics;

// What the routes read: the folders they serve, the catalog, the metrics, and the health report
// (made by the app, which knows the cluster and the shutdown state).
struct HttpSite {
  std::filesystem::path web_root;        // <assets>/web
  std::filesystem::path project_root;    // the folder above <assets>: protocol/js/, node_modules/
  const AvatarRegistry* avatars = nullptr;
  AvatarUploads* uploads = nullptr;      // null: POST /api/avatars is not served
  Metrics* metrics = nullptr;
  struct Health {
    bool serving = true;                 // false: 503 (stopping)
    std::string json;
  };
  std::function<Health()> health;
};

using HttpRequest = boost::beast::http::request<boost::beast::http::string_body>;
using HttpResponse = boost::beast::http::response<boost::beast::http::string_body>;
using FileResponse = boost::beast::http::response<boost::beast::http::file_body>;

// Either a small in-memory response or a file streamed from disk.
struct Routed {
  std::optional<HttpResponse> text;
  std::optional<FileResponse> file;
};

// The id of GET /api/avatars/<id> (one catalog entry), or nullopt for any other request.
std::optional<std::string> catalog_entry_id(const HttpRequest& req);

Routed route_http(const HttpRequest& req, const HttpSite& site);

}  // namespace embody::server
