// The room directory of a cluster, kept in Redis. Each node registers its public WebSocket URL
// under a lease it renews; a room belongs to the first node that claims it (a key with a lease,
// renewed by its owner); a node whose lease ran out loses its rooms to the next claimer.
//
// All Redis traffic runs on the directory's own thread with blocking hiredis calls and short
// timeouts, so neither the I/O threads nor the tick ever wait on Redis. Callbacks run on that
// thread; callers post back to their own strand. When Redis is unreachable the node keeps serving
// what it has and claims new rooms locally ("degraded"), then re-registers and re-claims its rooms
// when Redis is back.
//
// Hosting is fenced on the lease:
// - a room whose renewal finds another owner is handed to `lost` (the room manager fences it:
//   its users and later joins go to the new owner), so two nodes never serve one room for longer
//   than one renewal period;
// - a claim that no local room uses (its session closed before the answer, too_many_rooms) is
//   released: at once where the caller knows (release_if_unhosted), and by every renewal for any
//   claim older than a renewal period that `hosted` says no local room uses;
// - renewal is pipelined (one round trip per batch of rooms, not per room) and bounded in time;
// - the task queue is bounded: past kMaxTasks a claim is answered `busy` at once.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <map>
#include <chrono>
#include <string>
#include <thread>
#include <utility>
#include <vector>

struct redisContext;

namespace embody::server {

struct Metrics;

struct ClusterConfig {
  std::string redis_host = "127.0.0.1";
  uint16_t redis_port = 6379;
  std::string node_id;                  // unique per node
  std::string public_url;               // ws://host:port/ws that clients can reach
  uint32_t lease_ms = 3000;             // node and room leases; renewed every lease/3
};

enum class ClaimOutcome {
  owned,      // this node owns the room (new or already)
  elsewhere,  // another live node owns it: `url` says where
  degraded,   // Redis unreachable: serve it here
  busy,       // the directory's queue is full: refuse the join for now (server_busy)
};

struct Claim {
  ClaimOutcome outcome = ClaimOutcome::degraded;
  std::string url;
};

// "HOST:PORT" -> host and port; false when malformed.
bool parse_host_port(const std::string& text, std::string& host, uint16_t& port);

class ClusterDirectory {
 public:
  static constexpr size_t kMaxTasks = 4096;
  static constexpr size_t kRenewBatch = 256;

  ClusterDirectory(ClusterConfig config, Metrics& metrics);
  ~ClusterDirectory();

  // What the directory needs to know of this node's rooms, set before start(); both are called
  // on the directory thread. `hosted`: whether a local room of that name has users or a join on
  // its way. `lost`: another node owns the room now (its URL): stop serving it.
  void set_local_rooms(std::function<bool(const std::string&)> hosted,
                       std::function<void(const std::string& room, const std::string& owner_url)> lost);
  void start();
  void stop();

  // Claims `room` for this node; `done` runs on the directory thread.
  void claim(const std::string& room, std::function<void(Claim)> done);
  // Gives up a room this node owns (its last user left).
  void release(const std::string& room);
  // Gives up a claim unless a local room uses it (a claim whose session has gone).
  void release_if_unhosted(const std::string& room);

  bool redis_up() const { return up_.load(std::memory_order_relaxed); }
  const ClusterConfig& config() const { return config_; }

 private:
  void run();
  bool ensure_connected();
  void disconnect();
  bool enqueue(std::function<void()> task);
  void renew();
  bool renew_rooms(std::chrono::steady_clock::time_point deadline);
  void release_unused_claims();
  std::string node_url(const std::string& node_id);
  Claim do_claim(const std::string& room, bool retried = false);
  void do_release(const std::string& room);

  ClusterConfig config_;
  Metrics& metrics_;
  redisContext* ctx_ = nullptr;               // directory thread only
  std::map<std::string, std::chrono::steady_clock::time_point> owned_;  // room -> claimed at; directory thread only
  std::function<bool(const std::string&)> hosted_;
  std::function<void(const std::string&, const std::string&)> lost_;
  std::vector<std::pair<std::string, std::string>> lost_rooms_;  // room, new owner: renew_rooms' scratch
  std::atomic<bool> up_{false};
  bool was_up_ = false;

  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace embody::server
