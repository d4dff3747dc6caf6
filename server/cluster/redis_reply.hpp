// One hiredis reply, freed when it goes out of scope: what the cluster's Redis users
// (cluster_directory, redis_avatar_store) read their commands' answers through.
#pragma once

#include <hiredis/hiredis.h>

#include <string>

namespace embody::server {

struct RedisReply {
  redisReply* r = nullptr;
  explicit RedisReply(void* p) : r(static_cast<redisReply*>(p)) {}
  ~RedisReply() {
    if (r) freeReplyObject(r);
  }
  RedisReply(const RedisReply&) = delete;
  RedisReply& operator=(const RedisReply&) = delete;
  // An answer that is not an error (null: the connection failed or timed out).
  bool ok() const { return r && r->type != REDIS_REPLY_ERROR; }
  // A string or status answer, else "".
  std::string str() const { return r && (r->type == REDIS_REPLY_STRING || r->type == REDIS_REPLY_STATUS) ? std::string(r->str, r->len) : ""; }
  // The error's text, or "no reply".
  std::string error() const { return r && r->type == REDIS_REPLY_ERROR ? std::string(r->str, r->len) : "no reply"; }
};

}  // namespace embody::server
