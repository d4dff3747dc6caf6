// Helpers the cluster tests share: following redirects the way clients do, and plain Redis
// commands against the test's own redis-server (the directory the nodes write).
#pragma once

#include <hiredis/hiredis.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {

// The port of a node's WebSocket URL (ws://127.0.0.1:PORT/ws).
inline uint16_t port_of(const std::string& url) {
  auto colon = url.rfind(':');
  return static_cast<uint16_t>(std::stoi(url.substr(colon + 1)));
}

// Says hello at `port` and follows redirects as the web client and the simulator do. Returns the
// welcome and sets `landed` to the port of the node that took the user; nullopt when no node took it.
inline std::optional<nlohmann::json> join_following(WsClient& c, uint16_t port, const std::string& name,
                                                    const std::string& room, uint16_t& landed) {
  for (int hop = 0; hop < 3; ++hop) {
    c = WsClient();
    try {
      c.connect(port);
    } catch (const std::exception&) {
      return std::nullopt;
    }
    c.send_text(hello(name, room));
    auto m = c.read_until([](const WsMessage& m) {
      if (m.binary) return false;
      auto t = nlohmann::json::parse(m.data, nullptr, false).value("type", "");
      return t == "welcome" || t == "redirect" || t == "error";
    });
    if (!m) return std::nullopt;
    auto j = nlohmann::json::parse(m->data);
    if (j["type"] == "welcome") {
      landed = port;
      return j;
    }
    if (j["type"] != "redirect") return std::nullopt;
    port = port_of(j["url"]);
  }
  return std::nullopt;
}

// The string at `key`, or "" (no such key, or Redis unreachable).
inline std::string redis_get(uint16_t port, const std::string& key) {
  redisContext* ctx = redisConnect("127.0.0.1", port);
  std::string out;
  if (ctx && !ctx->err) {
    auto* r = static_cast<redisReply*>(redisCommand(ctx, "GET %s", key.c_str()));
    if (r && r->type == REDIS_REPLY_STRING) out.assign(r->str, r->len);
    if (r) freeReplyObject(r);
  }
  if (ctx) redisFree(ctx);
  return out;
}

// The keys matching `pattern` (KEYS: fine for a test's own tiny Redis).
inline std::vector<std::string> redis_keys(uint16_t port, const std::string& pattern) {
  redisContext* ctx = redisConnect("127.0.0.1", port);
  std::vector<std::string> out;
  if (ctx && !ctx->err) {
    auto* r = static_cast<redisReply*>(redisCommand(ctx, "KEYS %s", pattern.c_str()));
    if (r && r->type == REDIS_REPLY_ARRAY)
      for (size_t i = 0; i < r->elements; ++i) out.emplace_back(r->element[i]->str, r->element[i]->len);
    if (r) freeReplyObject(r);
  }
  if (ctx) redisFree(ctx);
  return out;
}

// SET key value PX ms; whether Redis said OK.
inline bool redis_set_px(uint16_t port, const std::string& key, const std::string& value, unsigned ms) {
  redisContext* ctx = redisConnect("127.0.0.1", port);
  bool ok = false;
  if (ctx && !ctx->err) {
    auto* r = static_cast<redisReply*>(redisCommand(ctx, "SET %s %s PX %u", key.c_str(), value.c_str(), ms));
    ok = r && r->type == REDIS_REPLY_STATUS && std::string(r->str, r->len) == "OK";
    if (r) freeReplyObject(r);
  }
  if (ctx) redisFree(ctx);
  return ok;
}

}  // namespace embody::test
