// The room directory of a cluster, kept in Redis. Each node registers its public WebSocket URL
// under a lease it renews; a room belongs to the first node that claims it (a key with a lease,
// renewed by its owner); a node whose lease ran out loses its rooms to the next claimer.
//
// All Redis traffic runs on the directory's own thread with blocking hiredis calls and short
// timeouts, so neither the I/O threads nor the tick ever wait on Redis. Callbacks run on that
// thread; callers post back to their own strand. When Redis is unreachable the node keeps serving
// what it has and claims new rooms locally ("degraded"), then re-registers and re-claims its rooms
// when Redis is back.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <set>
#include <string>
#include <thread>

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
};

struct Claim {
  ClaimOutcome outcome = ClaimOutcome::degraded;
  std::string url;
};

// "HOST:PORT" -> host and port; false when malformed.
bool parse_host_port(const std::string& text, std::string& host, uint16_t& port);

class ClusterDirectory {
 public:
  ClusterDirectory(ClusterConfig config, Metrics& metrics);
  ~ClusterDirectory();

  void start();
  void stop();

  // Claims `room` for this node; `done` runs on the directory thread.
  void claim(const std::string& room, std::function<void(Claim)> done);
  // Gives up a room this node owns (its last user left).
  void release(const std::string& room);

  bool redis_up() const { return up_.load(std::memory_order_relaxed); }
  const ClusterConfig& config() const { return config_; }

 private:
  void run();
  bool ensure_connected();
  void disconnect();
  void renew();
  Claim do_claim(const std::string& room);
  void do_release(const std::string& room);

  ClusterConfig config_;
  Metrics& metrics_;
  redisContext* ctx_ = nullptr;               // directory thread only
  std::set<std::string> owned_;               // directory thread only
  std::atomic<bool> up_{false};
  bool was_up_ = false;

  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace embody::server
