// What the chaos controller asks the server directly (blocking, bounded, from the main thread):
// an HTTP GET (/healthz, /metrics, /api/avatars), whether its process lives, and the room claims
// its Redis holds.
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

#include "chaos_options.hpp"

namespace embody::sim::chaos {

struct HttpAnswer {
  unsigned status = 0;
  std::string body;
};

// GET http://url.host:url.port`path` within `timeout_s`. nullopt (and `error`) when no answer.
std::optional<HttpAnswer> http_get(const WsUrl& url, const std::string& path, double timeout_s, std::string& error);

// The process exists and is not a zombie. `why` says what is wrong otherwise.
bool process_alive(pid_t pid, std::string& why);

// Every embody:room:* key (SCAN, so a large Redis is not blocked). nullopt: Redis did not answer.
std::optional<std::vector<std::string>> redis_room_keys(const RedisAddress& redis, std::string& error);

// The catalog's avatar ids from /api/avatars ("" entries skipped).
std::vector<std::string> avatar_ids(const std::string& catalog_json);

}  // namespace embody::sim::chaos
