#include "net/http_routes.hpp"

#include <nlohmann/json.hpp>

#include "avatars/avatar_registry.hpp"
#include "app/metrics.hpp"
#include "net/static_files.hpp"

namespace embody::server {

namespace http = boost::beast::http;

namespace {

HttpResponse make_text(const HttpRequest& req, http::status status, std::string_view type, std::string body) {
  HttpResponse res{status, req.version()};
  res.set(http::field::server, "embody");
  res.set(http::field::content_type, type);
  res.set(http::field::cache_control, "no-store");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

Routed text(const HttpRequest& req, http::status status, std::string_view type, std::string body) {
  Routed r;
  r.text = make_text(req, status, type, std::move(body));
  return r;
}

Routed not_found(const HttpRequest& req, std::string_view what) {
  return text(req, http::status::not_found, "text/plain; charset=utf-8", "not found: " + std::string(what) + "\n");
}

Routed serve_file(const HttpRequest& req, const std::filesystem::path& file, bool cache) {
  http::file_body::value_type body;
  boost::beast::error_code ec;
  body.open(file.c_str(), boost::beast::file_mode::scan, ec);
  if (ec) return not_found(req, file.filename().string());
  const auto size = body.size();
  Routed r;
  r.file.emplace(std::piecewise_construct, std::make_tuple(std::move(body)), std::make_tuple(http::status::ok, req.version()));
  r.file->set(http::field::server, "embody");
  r.file->set(http::field::content_type, mime_type(file));
  r.file->set(http::field::cache_control, cache ? "public, max-age=3600" : "no-cache");
  r.file->content_length(size);
  r.file->keep_alive(req.keep_alive());
  if (req.method() == http::verb::head) {
    Routed h;
    h.text = make_text(req, http::status::ok, mime_type(file), "");
    h.text->content_length(size);
    return h;
  }
  return r;
}

Routed health(const HttpRequest& req, const HttpSite& site) {
  HttpSite::Health h = site.health ? site.health() : HttpSite::Health{true, R"({"status":"ok"})"};
  return text(req, h.serving ? http::status::ok : http::status::service_unavailable, "application/json", std::move(h.json));
}

}  // namespace

std::optional<std::string> catalog_entry_id(const HttpRequest& req) {
  if (req.method() != http::verb::get && req.method() != http::verb::head) return std::nullopt;
  std::string_view target = req.target();
  target = target.substr(0, target.find('?'));
  constexpr std::string_view kPrefix = "/api/avatars/";
  if (target.size() <= kPrefix.size() || target.substr(0, kPrefix.size()) != kPrefix) return std::nullopt;
  auto id = percent_decode(target.substr(kPrefix.size()));
  if (!id || id->empty() || id->size() > 128 || id->find('/') != std::string::npos) return std::nullopt;
  return id;
}

Routed route_http(const HttpRequest& req, const HttpSite& site) {
  site.metrics->http_requests.fetch_add(1, std::memory_order_relaxed);
  if (req.method() != http::verb::get && req.method() != http::verb::head)
    return text(req, http::status::method_not_allowed, "text/plain; charset=utf-8", "only GET and HEAD\n");
  std::string_view target = req.target();
  if (auto q = target.find('?'); q != std::string_view::npos) target = target.substr(0, q);
  auto decoded = percent_decode(target);
  if (!decoded || decoded->empty() || (*decoded)[0] != '/')
    return text(req, http::status::bad_request, "text/plain; charset=utf-8", "bad request target\n");
  const std::string& path = *decoded;

  if (path == "/healthz") return health(req, site);
  if (path == "/metrics") return text(req, http::status::ok, "text/plain; version=0.0.4", site.metrics->render());
  if (path == "/api/avatars") return text(req, http::status::ok, "application/json", *site.avatars->catalog_json());
  // One entry: what a page asks for an avatar it does not know (in a cluster the session has
  // fetched it from the shared store first, when this node lacked it: net/http_session).
  if (auto id = catalog_entry_id(req)) {
    if (const Avatar* a = site.avatars->find(*id)) return text(req, http::status::ok, "application/json", catalog_entry(*a).dump());
    return text(req, http::status::not_found, "application/json",
                nlohmann::json{{"code", "unknown_avatar"}, {"message", "no avatar of that id here"}}.dump() + "\n");
  }
  if (path.rfind("/avatars/", 0) == 0) {
    // /avatars/<id> (the model) or /avatars/<id>/<file> (a file the model references: a .gltf's
    // buffers and images). Ids come from the catalog only, files from that avatar's own list only:
    // nothing else under the avatars folder is served.
    std::string rest = path.substr(9);
    std::string id = rest.substr(0, rest.find('/'));
    const Avatar* a = site.avatars->find(id);
    if (!a) return not_found(req, "that avatar");
    if (rest.size() == id.size()) return serve_file(req, a->file, true);
    const std::string wanted = rest.substr(id.size() + 1);
    if (std::find(a->files.begin(), a->files.end(), wanted) == a->files.end()) return not_found(req, "that file");
    auto file = resolve_under(a->file.parent_path(), wanted);
    if (!file) return not_found(req, "that file");
    return serve_file(req, *file, true);
  }
  if (path.rfind("/node_modules/", 0) == 0) {
    // three.js and friends, installed from npm by the setup; served from the checkout.
    auto file = resolve_under(site.project_root / "node_modules", path.substr(14));
    if (!file) return not_found(req, path);
    return serve_file(req, *file, true);
  }
  if (path.rfind("/protocol/", 0) == 0) {
    // The browser codec, served from the protocol library's own folder (one copy, never drifting).
    auto file = resolve_under(site.project_root / "protocol" / "js", path.substr(10));
    if (!file) return not_found(req, path);
    return serve_file(req, *file, false);
  }
  auto file = resolve_under(site.web_root, path.substr(1));
  if (!file) return not_found(req, path);
  return serve_file(req, *file, false);
}

}  // namespace embody::server
