#include "cluster/cluster_directory.hpp"

#include <hiredis/hiredis.h>
#include <spdlog/spdlog.h>

#include "cluster/redis_reply.hpp"

#include <charconv>
#include <chrono>

#include "app/metrics.hpp"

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

void ClusterDirectory::set_local_rooms(std::function<bool(const std::string&)> hosted,
                                       std::function<void(const std::string&, const std::string&)> lost) {
  hosted_ = std::move(hosted);
  lost_ = std::move(lost);
}

bool ClusterDirectory::enqueue(std::function<void()> task) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ || tasks_.size() >= kMaxTasks) return false;
    tasks_.push_back(std::move(task));
  }
  wake_.notify_one();
  return true;
}

void ClusterDirectory::claim(const std::string& room, std::function<void(Claim)> done) {
  auto shared_done = std::make_shared<std::function<void(Claim)>>(std::move(done));
  if (!enqueue([this, room, shared_done] { (*shared_done)(do_claim(room)); })) (*shared_done)({ClaimOutcome::busy, ""});
}

void ClusterDirectory::release(const std::string& room) {
  // Dropped when the queue is full: the next renewal releases a claim no local room uses.
  enqueue([this, room] { do_release(room); });
}

void ClusterDirectory::release_if_unhosted(const std::string& room) {
  enqueue([this, room] {
    if (!hosted_ || !hosted_(room)) do_release(room);
  });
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
    std::vector<std::string> rooms;
    for (const auto& [room, _] : owned_) rooms.push_back(room);
    for (const auto& room : rooms) do_release(room);
    RedisReply(redisCommand(ctx_, "DEL %s", (kNodePrefix + config_.node_id).c_str()));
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
  const auto started = std::chrono::steady_clock::now();
  RedisReply node(redisCommand(ctx_, "SET %s %s PX %u", (kNodePrefix + config_.node_id).c_str(), config_.public_url.c_str(),
                          config_.lease_ms));
  if (!node.ok()) return disconnect();
  if (!was_up_) spdlog::info("redis {}:{}: node '{}' registered at {}", config_.redis_host, config_.redis_port,
                             config_.node_id, config_.public_url);
  was_up_ = true;
  up_ = true;
  metrics_.redis_up.store(1, std::memory_order_relaxed);
  release_unused_claims();
  // Bounded: a renewal that cannot finish within a third of the lease says so, and the rooms it
  // did not reach are renewed first next time (std::map order rotates through them below).
  const auto deadline = started + std::chrono::milliseconds(config_.lease_ms / 3);
  if (!renew_rooms(deadline))
    spdlog::warn("cluster: renewing {} room leases took longer than {} ms", owned_.size(), config_.lease_ms / 3);
}

// Claims older than a renewal period that no local room uses are given back (their session went
// away before the claim was answered, or the room was refused locally).
void ClusterDirectory::release_unused_claims() {
  if (!hosted_) return;
  const auto now = std::chrono::steady_clock::now();
  const auto grace = std::chrono::milliseconds(std::max<uint32_t>(config_.lease_ms / 3, 250));
  std::vector<std::string> unused;
  for (const auto& [room, claimed_at] : owned_)
    if (now - claimed_at > grace && !hosted_(room)) unused.push_back(room);
  for (const auto& room : unused) do_release(room);
}

// One pipelined batch of renewals per round trip. Returns false when the deadline passed first.
bool ClusterDirectory::renew_rooms(std::chrono::steady_clock::time_point deadline) {
  std::vector<std::string> rooms;
  rooms.reserve(owned_.size());
  for (const auto& [room, _] : owned_) rooms.push_back(room);
  for (size_t first = 0; first < rooms.size(); first += kRenewBatch) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    const size_t last = std::min(rooms.size(), first + kRenewBatch);
    for (size_t i = first; i < last; ++i)
      redisAppendCommand(ctx_, "EVAL %s 1 %s %s %u", kRenewScript, (kRoomPrefix + rooms[i]).c_str(), config_.node_id.c_str(),
                         config_.lease_ms);
    for (size_t i = first; i < last; ++i) {
      void* raw = nullptr;
      if (redisGetReply(ctx_, &raw) != REDIS_OK) {
        disconnect();
        return true;  // Redis went away: degraded, not slow
      }
      RedisReply r(raw);
      if (!r.ok()) continue;
      const std::string owner = r.str();
      if (owner == config_.node_id) continue;
      // Taken while we could not renew (a partition): the other node owns it now. Fenced here:
      // our users and later joins go there.
      spdlog::warn("room '{}' is now owned by node '{}': sending its users there", rooms[i], owner);
      owned_.erase(rooms[i]);
      lost_rooms_.emplace_back(rooms[i], owner);
    }
  }
  // The owners' URLs after the pipeline (a GET in the middle of it would read a renewal's reply).
  for (const auto& [room, owner] : std::exchange(lost_rooms_, {}))
    if (lost_) lost_(room, node_url(owner));
  return true;
}

std::string ClusterDirectory::node_url(const std::string& node_id) {
  if (!ctx_) return "";
  RedisReply url(redisCommand(ctx_, "GET %s", (kNodePrefix + node_id).c_str()));
  if (!url.ok()) {
    disconnect();
    return "";
  }
  return url.str();
}

Claim ClusterDirectory::do_claim(const std::string& room, bool retried) {
  // Served here when Redis cannot be asked; the renew loop claims it for real once Redis is back.
  const auto now = std::chrono::steady_clock::now();
  if (!ensure_connected()) {
    owned_.insert_or_assign(room, now);
    return {ClaimOutcome::degraded, ""};
  }
  RedisReply r(redisCommand(ctx_, "EVAL %s 1 %s %s %u %s", kClaimScript, (kRoomPrefix + room).c_str(), config_.node_id.c_str(),
                       config_.lease_ms, kNodePrefix.c_str()));
  if (!r.ok()) {
    disconnect();
    owned_.insert_or_assign(room, now);
    return {ClaimOutcome::degraded, ""};
  }
  const std::string owner = r.str();
  if (owner == config_.node_id) {
    owned_.insert_or_assign(room, now);
    return {ClaimOutcome::owned, ""};
  }
  const std::string url = node_url(owner);
  if (!url.empty()) return {ClaimOutcome::elsewhere, url};
  if (ctx_ && !retried) return do_claim(room, true);  // the owner's lease ran out between the calls: claim again
  // Redis went away: served here for now; the renewal claims it for real, or fences it.
  owned_.insert_or_assign(room, now);
  return {ClaimOutcome::degraded, ""};
}

void ClusterDirectory::do_release(const std::string& room) {
  owned_.erase(room);
  if (!ensure_connected()) return;
  RedisReply r(redisCommand(ctx_, "EVAL %s 1 %s %s", kReleaseScript, (kRoomPrefix + room).c_str(), config_.node_id.c_str()));
  if (!r.ok()) disconnect();
}

}  // namespace embody::server
