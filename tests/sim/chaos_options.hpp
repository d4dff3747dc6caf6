// embody-sim --chaos: the command line of the chaos mode (issue 13). Every bound of a run in one
// struct, checked once at start; everything it talks to is on this machine.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "chaos_schedule.hpp"
#include "sim_options.hpp"

namespace embody::sim::chaos {

struct RedisAddress {
  std::string host;  // loopback only, as the server URL
  uint16_t port = 0;
};

struct ChaosOptions {
  WsUrl url;
  double seconds = 60;              // actors run this long (checkpoints included), then everyone leaves
  size_t users = 24;                // actors, dealt over the kinds by chaos_schedule's mix
  size_t rooms = 3;                 // shared rooms chaos-0 .. chaos-(R-1); a few more come and go
  uint64_t seed = 1;                // the whole schedule follows from it
  double checkpoint_every = 10;     // seconds between quiescent checkpoints
  double settle = 1.0;              // after the actors pause: let their closes land
  double settle_timeout = 5.0;      // then poll this long for the server to agree
  // Memory after everyone left may exceed the start by 25% plus this. A sanitizer build's server
  // keeps freed memory in quarantine (ASan: 256 MB): its runs pass more, and leave leaks to
  // LeakSanitizer at the server's exit.
  double memory_slack_mb = 16.0;
  pid_t server_pid = 0;             // 0: not checked
  std::optional<RedisAddress> redis;
  uint32_t lease_ms = 3000;         // the server's --lease-ms (claims are checked after 3x it)
  std::vector<ActorKind> only;      // empty: the full mix; else only these kinds
  std::string json_path;
  bool quiet = false;
};

inline constexpr double kMaxChaosSeconds = 4 * 3600.0;
inline constexpr size_t kMaxChaosUsers = 500;

struct ParsedChaos {
  std::optional<ChaosOptions> options;  // nullopt: stop with exit_code (help or error)
  int exit_code = 0;
  std::string message;
};

// True when `args` ask for the chaos mode (they hold --chaos).
bool wants_chaos(const std::vector<std::string>& args);
ParsedChaos parse_chaos_options(const std::vector<std::string>& args);
std::optional<RedisAddress> parse_redis_address(const std::string& text, std::string& error);
std::string chaos_usage();

}  // namespace embody::sim::chaos
