// Fuzz target: the HTTP request path of the server's port, as HttpSession runs it. Bytes go
// through Beast's request parser with the server's limits (8 KiB of header, 16 KiB of body),
// pipelined requests one after another as on a keep-alive connection; an upgrade to /ws goes to
// the Origin check; anything else to embody::server::route_http against an HttpSite over
// the real assets folder (the web client, the three default avatars, /metrics, /healthz).
//
// Promises checked: route_http answers every request with exactly one response; a text response
// carries a status and a Content-Length equal to its body; a file response names a regular file
// that lies under one of the four folders the server serves (assets/web, the avatars' folder,
// node_modules, protocol/js) - whatever the target's dots, escapes and symlinks.
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket/rfc6455.hpp>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>
#include <string_view>
#include <unistd.h>

#include "avatars/avatar_registry.hpp"
#include "app/config.hpp"
#include "app/metrics.hpp"
#include "fuzz_check.hpp"
#include "net/http_routes.hpp"
#include "net/origin_check.hpp"
#include "test_paths.hpp"

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace fs = std::filesystem;
using namespace embody::server;

struct Fixture {
  Metrics metrics;
  std::unique_ptr<AvatarRegistry> avatars;
  HttpSite site;
  std::vector<fs::path> roots;  // canonical; a served file must lie under one of them

  Fixture() {
    const fs::path assets = embody::test::source_dir() / "assets";
    const fs::path avatar_root = assets / "avatars";
    site.web_root = assets / "web";
    site.project_root = fs::canonical(assets).parent_path();
    avatars = AvatarRegistry::load(avatar_root, Limits{}.max_avatar_bytes);
    metrics.avatars = static_cast<int64_t>(avatars->size());
    site.avatars = avatars.get();
    site.metrics = &metrics;
    std::error_code ec;
    for (const fs::path& p : {site.web_root, avatar_root, site.project_root / "node_modules",
                              site.project_root / "protocol" / "js"}) {
      auto c = fs::canonical(p, ec);
      if (!ec) roots.push_back(c);
    }
  }
};

Fixture& fixture() {
  static Fixture* f = new Fixture;  // never destroyed: libFuzzer exits from anywhere
  return *f;
}

bool under(const fs::path& file, const fs::path& root) {
  auto r = root.begin(), f = file.begin();
  for (; r != root.end(); ++r, ++f)
    if (f == file.end() || *f != *r) return false;
  return f != file.end();
}

void check_file_response(FileResponse& res) {
  Fixture& fx = fixture();
  FUZZ_CHECK(res.result() == http::status::ok);
  const int fd = res.body().file().native_handle();
  FUZZ_CHECK(fd >= 0);
  char link[4096];
  const std::string proc = "/proc/self/fd/" + std::to_string(fd);
  const ssize_t n = readlink(proc.c_str(), link, sizeof link - 1);
  if (n <= 0) return;  // no /proc: nothing more to check
  const fs::path file(std::string(link, static_cast<size_t>(n)));
  bool inside = false;
  for (const auto& root : fx.roots) inside = inside || under(file, root);
  if (!inside) std::fprintf(stderr, "served a file outside the served folders: %s\n", file.c_str());
  FUZZ_CHECK(inside);
  FUZZ_CHECK(fs::is_regular_file(file));
}

void handle(const HttpRequest& req) {
  Fixture& fx = fixture();
  if (beast::websocket::is_upgrade(req)) {
    std::string_view target = req.target();
    if (target.substr(0, target.find('?')) == "/ws") {
      // What the upgrade checks before a session exists; the session itself needs a socket.
      const std::string_view origin = req[http::field::origin];
      origin_allowed("", origin);
      const bool ok = origin_allowed("https://vr.example.com,http://localhost:8080", origin);
      if (origin.empty()) FUZZ_CHECK(ok);
      return;
    }
  }
  Routed routed = route_http(req, fx.site);
  FUZZ_CHECK(routed.text.has_value() != routed.file.has_value());
  if (routed.text) {
    HttpResponse& res = *routed.text;
    FUZZ_CHECK(res.result_int() >= 200 && res.result_int() < 600);
    if (req.method() != http::verb::head) FUZZ_CHECK(res.payload_size() && *res.payload_size() == res.body().size());
    std::ostringstream wire;
    wire << res;  // serialises as the session would write it
    FUZZ_CHECK(!wire.str().empty());
  } else {
    check_file_response(*routed.file);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fixture();
  std::string_view in(reinterpret_cast<const char*>(data), size);
  // Up to four pipelined requests, each with a fresh parser as HttpSession::do_read makes.
  for (int request = 0; request < 4 && !in.empty(); ++request) {
    http::request_parser<http::string_body> parser;
    parser.header_limit(8 * 1024);
    parser.body_limit(16 * 1024);
    parser.eager(true);
    beast::error_code ec;
    while (!parser.is_done() && !in.empty()) {
      const size_t used = parser.put(boost::asio::buffer(in.data(), in.size()), ec);
      in.remove_prefix(used);
      if (ec == http::error::need_more) {
        if (used == 0) break;
        ec = {};
        continue;
      }
      if (ec) return 0;  // the session answers nothing and closes
    }
    if (!parser.is_done()) {
      // The peer closed mid-request.
      parser.put_eof(ec);
      if (ec || !parser.is_done()) return 0;
    }
    handle(parser.get());
  }
  return 0;
}
