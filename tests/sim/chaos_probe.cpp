#include "chaos_probe.hpp"

#include <hiredis/hiredis.h>
#include <signal.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cerrno>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

namespace embody::sim::chaos {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

std::optional<HttpAnswer> http_get(const WsUrl& url, const std::string& path, double timeout_s, std::string& error) {
  try {
    net::io_context ioc;
    tcp::resolver resolver(ioc);
    beast::tcp_stream stream(ioc);
    const auto timeout = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s));
    stream.expires_after(timeout);
    http::request<http::empty_body> req{http::verb::get, path, 11};
    req.set(http::field::host, url.host + ":" + std::to_string(url.port));
    req.set(http::field::connection, "close");
    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(8 << 20);
    beast::error_code ec;
    // Asynchronous with run_for: the stream's timeout bounds every step, the whole GET included.
    stream.async_connect(resolver.resolve(url.host, std::to_string(url.port)), [&](beast::error_code e, auto) {
      if (e) return void(ec = e);
      http::async_write(stream, req, [&](beast::error_code e2, size_t) {
        if (e2) return void(ec = e2);
        http::async_read(stream, buffer, parser, [&](beast::error_code e3, size_t) { ec = e3; });
      });
    });
    ioc.run_for(timeout + std::chrono::milliseconds(200));
    if (!ioc.stopped()) ec = beast::error::timeout;
    if (ec) {
      error = path + ": " + ec.message();
      return std::nullopt;
    }
    return HttpAnswer{parser.get().result_int(), parser.get().body()};
  } catch (const std::exception& e) {
    error = path + ": " + e.what();
    return std::nullopt;
  }
}

bool process_alive(pid_t pid, std::string& why) {
  if (kill(pid, 0) != 0 && errno == ESRCH) {
    why = "process " + std::to_string(pid) + " is gone";
    return false;
  }
  // /proc/PID/stat: "pid (comm) S ..." - the state follows the last ')'.
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), {});
  const size_t paren = stat.rfind(')');
  if (paren != std::string::npos && paren + 2 < stat.size() && (stat[paren + 2] == 'Z' || stat[paren + 2] == 'X')) {
    why = "process " + std::to_string(pid) + " has exited (zombie)";
    return false;
  }
  return true;
}

std::optional<std::vector<std::string>> redis_room_keys(const RedisAddress& redis, std::string& error) {
  const timeval timeout{2, 0};
  std::unique_ptr<redisContext, void (*)(redisContext*)> ctx(redisConnectWithTimeout(redis.host.c_str(), redis.port, timeout),
                                                            redisFree);
  if (!ctx || ctx->err) {
    error = "redis " + redis.host + ":" + std::to_string(redis.port) + ": " + (ctx ? ctx->errstr : "no context");
    return std::nullopt;
  }
  redisSetTimeout(ctx.get(), timeout);
  std::vector<std::string> keys;
  std::string cursor = "0";
  for (int rounds = 0; rounds < 10000; ++rounds) {  // bounded even against a huge Redis
    auto* r = static_cast<redisReply*>(redisCommand(ctx.get(), "SCAN %s MATCH embody:room:* COUNT 1000", cursor.c_str()));
    if (!r || r->type != REDIS_REPLY_ARRAY || r->elements != 2) {
      error = "redis SCAN: " + std::string(r ? "unexpected reply" : ctx->errstr);
      if (r) freeReplyObject(r);
      return std::nullopt;
    }
    cursor.assign(r->element[0]->str, r->element[0]->len);
    for (size_t i = 0; i < r->element[1]->elements; ++i)
      keys.emplace_back(r->element[1]->element[i]->str, r->element[1]->element[i]->len);
    freeReplyObject(r);
    if (cursor == "0") break;
  }
  return keys;
}

std::vector<std::string> avatar_ids(const std::string& catalog_json) {
  std::vector<std::string> out;
  auto j = nlohmann::json::parse(catalog_json, nullptr, false);
  if (!j.is_array()) return out;
  for (const auto& a : j)
    if (a.is_object() && a.contains("id") && a["id"].is_string() && !a["id"].get<std::string>().empty())
      out.push_back(a["id"].get<std::string>());
  return out;
}

}  // namespace embody::sim::chaos
