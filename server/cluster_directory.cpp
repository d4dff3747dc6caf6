#include "cluster_directory.hpp"

#include <hiredis/hiredis.h>
#include <spdlog/spdlog.h>

#include <charconv>
#include <chrono>

#include "metrics.hpp"

namespace embody::server {

namespace {

const std::string kNodePrefix = "embody:node:";
const std::string kRoomPrefix = "embody:room:";

// Returns the room's owner after the call. Takes the room when it is free, already ours, or owned
// by a node whose own lease has run out (that node is dead: its rooms go to the next claimer).
const char* kClaimScript = R"lua(
local cur = redis.call('GET', KEYS[1])
if (not cur) or cur == ARGV[1] or redis.call('EXISTS', ARGV[3] .. cur) == 0 then
  redis.call('SET', KEYS[1], ARGV[1], 'PX', ARGV[2])
  return ARGV[1]
end
return cur
)lua";

// Renews a room lease if it is still ours; re-takes it if the key vanished (Redis restarted
// empty). Returns the owner.
const char* kRenewScript = R"lua(
local cur = redis.call('GET', KEYS[1])
if cur == ARGV[1] then redis.call('PEXPIRE', KEYS[1], ARGV[2]) return cur end
if not cur then redis.call('SET', KEYS[1], ARGV[1], 'PX', ARGV[2]) return ARGV[1] end
return cur
)lua";

const char* kReleaseScript = R"lua(
if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end
return 0
)lua";

struct Reply {
  redisReply* r = nullptr;
  explicit Reply(void* p) : r(static_cast<redisReply*>(p)) {}
  ~Reply() {
    if (r) freeReplyObject(r);
  }
  bool ok() const { return r && r->type != REDIS_REPLY_ERROR; }
  std::string str() const { return r && (r->type == REDIS_REPLY_STRING || r->type == REDIS_REPLY_STATUS) ? std::string(r->str, r->len) : ""; }
};

}  // namespace

bool parse_host_port(const std::string& text, std::string& host, uint16_t& port) {
  auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  host = text.substr(0, colon);
  unsigned v = 0;
  auto [p, ec] = std::from_chars(text.data() + colon + 1, text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size() || v == 0 || v > 65535) return false;
  port = static_cast<uint16_t>(v);
  return true;
}

ClusterDirectory::ClusterDirectory(ClusterConfig config, Metrics& metrics)
    : config_(std::move(config)), metrics_(metrics) {}

ClusterDirectory::~ClusterDirectory() { stop(); }

void ClusterDirectory::start() { thread_ = std::thread([this] { run(); }); }

void ClusterDirectory::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void ClusterDirectory::claim(const std::string& room, std::function<void(Claim)> done) {
  {
    std::lock_guard lock(mutex_);
    tasks_.push_back([this, room, done = std::move(done)] { done(do_claim(room)); });
  }
  wake_.notify_one();
}

void ClusterDirectory::release(const std::string& room) {
  {
    std::lock_guard lock(mutex_);
    tasks_.push_back([this, room] { do_release(room); });
  }
  wake_.notify_one();
}

void ClusterDirectory::run() {
  const auto period = std::chrono::milliseconds(config_.lease_ms / 3);
  auto next_renew = std::chrono::steady_clock::now();
  while (true) {
    std::deque<std::function<void()>> batch;
    {
      std::unique_lock lock(mutex_);
      wake_.wait_until(lock, next_renew, [&] { return stopping_ || !tasks_.empty(); });
      if (stopping_) break;
      batch.swap(tasks_);
    }
    for (auto& t : batch) t();
    if (std::chrono::steady_clock::now() >= next_renew) {
      renew();
      next_renew = std::chrono::steady_clock::now() + period;
    }
  }
  // Leaving on purpose: give the rooms back at once instead of letting their leases run out.
  if (ctx_) {
    for (const auto& room : std::set<std::string>(owned_)) do_release(room);
    Reply(redisCommand(ctx_, "DEL %s", (kNodePrefix + config_.node_id).c_str()));
  }
  disconnect();
}

bool ClusterDirectory::ensure_connected() {
  if (ctx_) return true;
  timeval tv{0, 300 * 1000};
  ctx_ = redisConnectWithTimeout(config_.redis_host.c_str(), config_.redis_port, tv);
  if (!ctx_ || ctx_->err) {
    if (was_up_ || !up_) {
      if (was_up_) spdlog::warn("redis {}:{} unreachable ({}): serving what this node has", config_.redis_host,
                                config_.redis_port, ctx_ ? ctx_->errstr : "no memory");
    }
    was_up_ = false;
    disconnect();
    return false;
  }
  redisSetTimeout(ctx_, tv);
  return true;
}

void ClusterDirectory::disconnect() {
  if (ctx_) redisFree(ctx_);
  ctx_ = nullptr;
  up_ = false;
  metrics_.redis_up.store(0, std::memory_order_relaxed);
}

void ClusterDirectory::renew() {
  if (!ensure_connected()) return;
  Reply node(redisCommand(ctx_, "SET %s %s PX %u", (kNodePrefix + config_.node_id).c_str(), config_.public_url.c_str(),
                          config_.lease_ms));
  if (!node.ok()) return disconnect();
  if (!was_up_) spdlog::info("redis {}:{}: node '{}' registered at {}", config_.redis_host, config_.redis_port,
                             config_.node_id, config_.public_url);
  was_up_ = true;
  up_ = true;
  metrics_.redis_up.store(1, std::memory_order_relaxed);
  for (auto it = owned_.begin(); it != owned_.end();) {
    Reply r(redisCommand(ctx_, "EVAL %s 1 %s %s %u", kRenewScript, (kRoomPrefix + *it).c_str(), config_.node_id.c_str(),
                         config_.lease_ms));
    if (!r.ok()) return disconnect();
    if (r.str() != config_.node_id) {
      // Taken while we could not renew (a partition): the other node now owns it; our users stay
      // until they leave, new joins go there.
      spdlog::warn("room '{}' is now owned by node '{}'", *it, r.str());
      it = owned_.erase(it);
    } else {
      ++it;
    }
  }
}

Claim ClusterDirectory::do_claim(const std::string& room) {
  // Served here when Redis cannot be asked; the renew loop claims it for real once Redis is back.
  if (!ensure_connected()) {
    owned_.insert(room);
    return {ClaimOutcome::degraded, ""};
  }
  Reply r(redisCommand(ctx_, "EVAL %s 1 %s %s %u %s", kClaimScript, (kRoomPrefix + room).c_str(), config_.node_id.c_str(),
                       config_.lease_ms, kNodePrefix.c_str()));
  if (!r.ok()) {
    disconnect();
    owned_.insert(room);
    return {ClaimOutcome::degraded, ""};
  }
  const std::string owner = r.str();
  if (owner == config_.node_id) {
    owned_.insert(room);
    return {ClaimOutcome::owned, ""};
  }
  Reply url(redisCommand(ctx_, "GET %s", (kNodePrefix + owner).c_str()));
  if (!url.ok()) {
    disconnect();
    return {ClaimOutcome::degraded, ""};
  }
  if (url.str().empty()) return {ClaimOutcome::degraded, ""};  // vanished between the calls
  return {ClaimOutcome::elsewhere, url.str()};
}

void ClusterDirectory::do_release(const std::string& room) {
  owned_.erase(room);
  if (!ensure_connected()) return;
  Reply r(redisCommand(ctx_, "EVAL %s 1 %s %s", kReleaseScript, (kRoomPrefix + room).c_str(), config_.node_id.c_str()));
  if (!r.ok()) disconnect();
}

}  // namespace embody::server
