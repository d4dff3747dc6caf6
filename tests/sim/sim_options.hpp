// embody-sim's command line: every bound of a run in one struct, checked once at start.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace embody::sim {

// A ws:// URL split into its parts. Only loopback hosts are accepted (the simulator is a load
// generator: it must never be pointed at somebody else's machine).
struct WsUrl {
  std::string host;   // "127.0.0.1" or "localhost" (or "::1")
  uint16_t port = 0;
  std::string target = "/ws";
  std::string text() const;
};

// Parses "ws://HOST:PORT/PATH". Returns nullopt and sets `error` for anything else: another
// scheme (wss is not needed on loopback), a missing port, a host that is not loopback.
std::optional<WsUrl> parse_ws_url(const std::string& url, std::string& error);

enum class SimMode { embody, echo };  // echo: the load floor (tests/load/echo_floor.cpp), no hello

struct SimOptions {
  WsUrl url;
  size_t users = 10;             // 1 .. kMaxUsers
  size_t rooms = 1;              // users are spread round-robin over rooms sim-0 .. sim-(R-1)
  double rate = 72.0;            // pose frames per second per user
  double duration = 10.0;        // seconds of measurement, after the ramp
  double ramp = 2.0;             // seconds over which the users connect
  double settle = 1.0;           // seconds after the ramp before measuring starts
  std::vector<std::string> motions = {"synthetic"};  // "synthetic" or BVH files, users cycle them
  std::string avatar;            // catalog id; "" = the server's default
  std::string json_path;         // the report; "" = stdout only
  std::string room_prefix = "sim-";
  unsigned threads = 1;          // 1 or 2
  SimMode mode = SimMode::embody;
  bool quiet = false;            // no progress lines
  bool hands = false;            // ask for "hands" and send 128-byte frames with moving finger curls
  // > 0: every user asks for "voice" and this share of them talks: a 60-byte voice frame (an Opus
  // packet's size at 24 kb/s) every 20 ms. 0: no one asks for voice.
  double talkers = 0.0;
};

inline constexpr size_t kMaxUsers = 10000;
inline constexpr double kMaxDuration = 3600.0;
inline constexpr double kMaxRate = 240.0;

struct ParsedOptions {
  std::optional<SimOptions> options;  // nullopt: stop with exit_code (help or error)
  int exit_code = 0;
  std::string message;
};

ParsedOptions parse_options(const std::vector<std::string>& args);
// Whether user `index` talks: floor((i+1) f) > floor(i f), so the talkers are spread evenly and
// their number is round(users x f) within one.
bool is_talker(size_t index, double fraction);
std::string usage();

}  // namespace embody::sim
