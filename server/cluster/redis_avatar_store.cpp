#include "cluster/redis_avatar_store.hpp"

#include <hiredis/hiredis.h>
#include <spdlog/spdlog.h>

#include "cluster/redis_reply.hpp"

#include <charconv>

namespace embody::server {

namespace {

const std::string kAvatarPrefix = "embody:avatar:";
const std::string kAvatarSet = "embody:avatars";

// Adds the avatar to the set and drops the oldest past the bound, with their bytes.
const char* kTrimScript = R"lua(
redis.call('ZADD', KEYS[1], ARGV[3], ARGV[4])
local over = redis.call('ZCARD', KEYS[1]) - tonumber(ARGV[1])
if over > 0 then
  local old = redis.call('ZRANGE', KEYS[1], 0, over - 1)
  for _, id in ipairs(old) do redis.call('DEL', ARGV[2] .. id) end
  redis.call('ZREMRANGEBYRANK', KEYS[1], 0, over - 1)
end
return over
)lua";


std::string element(const redisReply* array, size_t i) {
  const redisReply* e = array->element[i];
  return e->type == REDIS_REPLY_STRING ? std::string(e->str, e->len) : "";
}

}  // namespace

RedisAvatarStore::RedisAvatarStore(std::string host, uint16_t port, size_t max_kept, size_t max_bytes)
    : host_(std::move(host)), port_(port), max_kept_(max_kept), max_bytes_(max_bytes) {}

RedisAvatarStore::~RedisAvatarStore() {
  if (ctx_) redisFree(ctx_);
}

bool RedisAvatarStore::connected() {
  if (ctx_) return true;
  const auto now = std::chrono::steady_clock::now();
  if (now < next_attempt_) return false;
  next_attempt_ = now + std::chrono::seconds(1);
  timeval connect_timeout{0, 500'000};
  ctx_ = redisConnectWithTimeout(host_.c_str(), port_, connect_timeout);
  if (!ctx_ || ctx_->err) {
    spdlog::warn("avatar store: cannot reach redis {}:{}: {}", host_, port_, ctx_ ? ctx_->errstr : "out of memory");
    if (ctx_) redisFree(ctx_);
    ctx_ = nullptr;
    return false;
  }
  // Long enough for max-avatar-bytes over a slow link; this thread only serves uploads.
  timeval command_timeout{5, 0};
  redisSetTimeout(ctx_, command_timeout);
  return true;
}

void RedisAvatarStore::drop_connection(const char* what) {
  spdlog::warn("avatar store: {} failed: {}; reconnecting", what, ctx_ && ctx_->err ? ctx_->errstr : "redis error");
  if (ctx_) redisFree(ctx_);
  ctx_ = nullptr;
}

bool RedisAvatarStore::put(const std::string& id, const std::string& name, int64_t uploaded_at,
                           std::span<const unsigned char> bytes) {
  if (!connected()) return false;
  const std::string key = kAvatarPrefix + id;
  RedisReply exists(redisCommand(ctx_, "EXISTS %s", key.c_str()));
  if (!exists.ok()) {
    drop_connection("EXISTS");
    return false;
  }
  if (exists.r->type == REDIS_REPLY_INTEGER && exists.r->integer == 1) return true;
  const std::string when = std::to_string(uploaded_at);
  RedisReply set(redisCommand(ctx_, "HSET %s name %b uploaded_at %s bytes %b", key.c_str(), name.data(), name.size(),
                         when.c_str(), bytes.data(), bytes.size()));
  if (!set.ok()) {
    // A refusal (Redis at its maxmemory, say) keeps the connection; a dead link does not.
    spdlog::warn("avatar store: cannot keep {} ({} bytes): {}", id, bytes.size(), set.error());
    if (!set.r) drop_connection("HSET");
    return false;
  }
  const std::string bound = std::to_string(max_kept_);
  RedisReply trim(redisCommand(ctx_, "EVAL %s 1 %s %s %s %s %s", kTrimScript, kAvatarSet.c_str(), bound.c_str(),
                          kAvatarPrefix.c_str(), when.c_str(), id.c_str()));
  if (!trim.ok()) {
    spdlog::warn("avatar store: cannot list {}: {}", id, trim.error());
    if (!trim.r) drop_connection("EVAL");
    return false;
  }
  return true;
}

std::optional<SharedAvatar> RedisAvatarStore::get(const std::string& id) {
  if (!connected()) return std::nullopt;
  RedisReply r(redisCommand(ctx_, "HMGET %s name uploaded_at bytes", (kAvatarPrefix + id).c_str()));
  if (!r.ok()) {
    if (!r.r) drop_connection("HMGET");
    return std::nullopt;
  }
  if (r.r->type != REDIS_REPLY_ARRAY || r.r->elements != 3 || r.r->element[2]->type != REDIS_REPLY_STRING)
    return std::nullopt;  // not there
  const redisReply* bytes = r.r->element[2];
  if (bytes->len > max_bytes_) {
    spdlog::warn("avatar store: {} is {} bytes, over max-avatar-bytes here; not taken", id, bytes->len);
    return std::nullopt;
  }
  SharedAvatar avatar;
  avatar.id = id;
  avatar.name = element(r.r, 0);
  const std::string when = element(r.r, 1);
  std::from_chars(when.data(), when.data() + when.size(), avatar.uploaded_at);
  avatar.bytes.assign(reinterpret_cast<const unsigned char*>(bytes->str),
                      reinterpret_cast<const unsigned char*>(bytes->str) + bytes->len);
  return avatar;
}

}  // namespace embody::server
