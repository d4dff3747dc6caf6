#include "chaos_options.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>

namespace embody::sim::chaos {

namespace {

bool to_double(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(out);
}

template <class T>
bool to_int(const std::string& s, T& out) {
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return !s.empty() && ec == std::errc() && end == s.data() + s.size();
}

ParsedChaos fail(const std::string& message) {
  ParsedChaos p;
  p.exit_code = 2;
  p.message = message + "\n" + chaos_usage();
  return p;
}

bool parse_kinds(const std::string& list, std::vector<ActorKind>& out) {
  size_t at = 0;
  while (at <= list.size()) {
    const size_t comma = std::min(list.find(',', at), list.size());
    auto k = kind_from_name(std::string_view(list).substr(at, comma - at));
    if (!k) return false;
    out.push_back(*k);
    at = comma + 1;
  }
  return !out.empty();
}

// One option of the chaos mode; false when `a` is not one of its options or its value is bad
// (`error` says which).
bool parse_one(const std::string& a, const std::string& v, ChaosOptions& o, std::string& error) {
  auto bad = [&](const std::string& what) {
    error = a + ": " + what;
    return false;
  };
  if (a == "--chaos") {
    if (!to_double(v, o.seconds) || o.seconds < 1 || o.seconds > kMaxChaosSeconds) return bad("seconds in [1, 14400]");
  } else if (a == "--url") {
    auto url = parse_ws_url(v, error);
    if (!url) return false;
    o.url = *url;
  } else if (a == "--chaos-users") {
    if (!to_int(v, o.users) || o.users < 1 || o.users > kMaxChaosUsers) return bad("a count 1..500");
  } else if (a == "--chaos-rooms") {
    if (!to_int(v, o.rooms) || o.rooms < 1 || o.rooms > 50) return bad("a count 1..50");
  } else if (a == "--chaos-only") {
    if (!parse_kinds(v, o.only)) return bad("kinds among well_behaved,room_changer,avatar_flooder,ping_flooder,"
                                            "pose_flooder,staller,abrupt,malformed");
  } else if (a == "--seed") {
    if (!to_int(v, o.seed)) return bad("an unsigned integer");
  } else if (a == "--checkpoint-every") {
    if (!to_double(v, o.checkpoint_every) || o.checkpoint_every < 2 || o.checkpoint_every > 3600)
      return bad("seconds in [2, 3600]");
  } else if (a == "--settle-timeout") {
    if (!to_double(v, o.settle_timeout) || o.settle_timeout < 0.5 || o.settle_timeout > 120)
      return bad("seconds in [0.5, 120]");
  } else if (a == "--memory-slack-mb") {
    if (!to_double(v, o.memory_slack_mb) || o.memory_slack_mb < 0 || o.memory_slack_mb > 4096)
      return bad("megabytes in [0, 4096]");
  } else if (a == "--server-pid") {
    long pid = 0;
    if (!to_int(v, pid) || pid <= 1) return bad("a process id");
    o.server_pid = static_cast<pid_t>(pid);
  } else if (a == "--redis") {
    auto r = parse_redis_address(v, error);
    if (!r) return false;
    o.redis = *r;
  } else if (a == "--lease-ms") {
    if (!to_int(v, o.lease_ms) || o.lease_ms < 100 || o.lease_ms > 600000) return bad("milliseconds 100..600000");
  } else if (a == "--json") {
    o.json_path = v;
  } else {
    error = "unknown argument '" + a + "'";
    return false;
  }
  return true;
}

}  // namespace

bool wants_chaos(const std::vector<std::string>& args) {
  for (const auto& a : args)
    if (a == "--chaos") return true;
  return false;
}

std::optional<RedisAddress> parse_redis_address(const std::string& text, std::string& error) {
  const size_t colon = text.rfind(':');
  RedisAddress r;
  r.host = text.substr(0, colon);
  if (r.host != "127.0.0.1" && r.host != "localhost" && r.host != "::1") {
    error = "--redis: '" + text + "' is not a loopback HOST:PORT";
    return std::nullopt;
  }
  if (colon == std::string::npos || !to_int(text.substr(colon + 1), r.port) || r.port == 0) {
    error = "--redis: '" + text + "' needs a port";
    return std::nullopt;
  }
  return r;
}

std::string chaos_usage() {
  return "usage: embody-sim --chaos SECONDS --url ws://127.0.0.1:PORT/ws [--chaos-users N] [--chaos-rooms R]\n"
         "                  [--chaos-only KIND,...] [--seed S] [--checkpoint-every S] [--settle-timeout S]\n"
         "                  [--memory-slack-mb MB]\n"
         "                  [--server-pid PID] [--redis HOST:PORT] [--lease-ms MS] [--json FILE] [--quiet]\n"
         "\n"
         "Chaos mode: N actors (default 24) of eight kinds (well_behaved, room_changer, avatar_flooder,\n"
         "ping_flooder, pose_flooder, staller, abrupt, malformed) against a server on this machine for\n"
         "SECONDS, pausing every --checkpoint-every seconds (default 10) to compare the server's\n"
         "/metrics gauges, the rooms' snapshots and (with --redis) its claims with what the actors\n"
         "know; /healthz and --server-pid are watched the whole time. At the end everyone leaves and\n"
         "memory must come back near its start (start + 25% + --memory-slack-mb, default 16). Exit 0: no finding; 1: findings; 2: usage.\n";
}

ParsedChaos parse_chaos_options(const std::vector<std::string>& args) {
  ChaosOptions o;
  bool have_url = false;
  for (const auto& a : args) {
    if (a == "--help" || a == "-h") {  // anywhere, even where a value was due (--chaos --help)
      ParsedChaos p;
      p.message = chaos_usage();
      return p;
    }
  }
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--quiet") {
      o.quiet = true;
      continue;
    }
    if (i + 1 >= args.size()) return fail(a + " needs a value");
    std::string error;
    if (!parse_one(a, args[++i], o, error)) return fail(error);
    have_url = have_url || a == "--url";
  }
  if (!have_url) return fail("--url is required");
  ParsedChaos p;
  p.options = o;
  return p;
}

}  // namespace embody::sim::chaos
