// Server configuration: every setting has one name used as a flag (--tick-rate 72), an
// environment variable (EMBODY_TICK_RATE=72) and a config-file line (tick-rate = 72).
// Precedence: flags over environment over the file over defaults.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace embody::server {

// Every bound the server enforces, in one place.
struct Limits {
  size_t max_frame_bytes = 4096;         // any WebSocket message
  size_t max_json_bytes = 2048;          // a control message
  size_t max_json_depth = 8;
  size_t max_name_bytes = 64;            // user names and room names
  double max_pose_rate = 150.0;          // pose frames per second per client before refusal
  double max_voice_rate = 60.0;          // voice frames per second per client (a talker sends 50)
  size_t max_users_per_room = 64;
  size_t max_rooms = 1000;
  size_t max_connections = 5000;         // open WebSockets (too_many_connections past it)
  size_t max_http_connections = 512;     // connections not (yet) WebSockets: HTTP, upgrades, TLS handshakes
  size_t max_handshakes_per_ip = 64;     // of those, from one address at once
  // Per address group (an IPv4 address or an IPv6 /64; session/address_group.hpp). 100 open
  // WebSockets: a school's few classes (of about 30 headsets each) behind one NAT fit; one address
  // alone cannot take more than a fiftieth of max_connections.
  size_t max_connections_per_ip = 100;
  // Rooms one address group may create a minute (as many at once); joining a room that exists is
  // never counted. 60: a class opening a room per group at once fits, and one address needs over
  // a quarter of an hour to create max_rooms.
  double max_rooms_per_minute = 60.0;
  uint32_t stall_timeout_ms = 5000;      // a client that has not drained its snapshots this long is closed
  uint32_t hello_timeout_ms = 10000;     // time allowed between upgrade and hello
  uint32_t tls_handshake_timeout_ms = 5000;  // with TLS: time a new connection has to finish its handshake
  size_t max_avatar_bytes = 20u << 20;   // avatar files over this are refused (at start, and uploads)
  size_t max_uploads = 200;              // uploaded avatars kept (the oldest no one wears goes first)
  double uploads_per_minute = 6.0;       // POST /api/avatars from one address
  // Each avatar file is loaded in a worker process of its own (avatars/avatar_worker_client).
  // At most three run at once (two uploads, one fetch; at start, two), so 3 x 256 MB and the
  // server's own fit a 1 GB container; the largest corpus avatars peak far below it.
  size_t avatar_worker_memory_mb = 256;
  uint32_t avatar_worker_seconds = 10;
  float max_tracking_radius_m = 50.0f;   // poses further from the room origin are refused
  // A WebSocket's kernel send buffer (0: the OS default, often megabytes). Small, so that a slow
  // reader's snapshots wait in our one-deep slot, where a newer one replaces them, instead of
  // queueing seconds deep in the kernel.
  uint32_t socket_send_buffer = 16384;
};

struct Config {
  std::string host = "0.0.0.0";
  uint16_t port = 8080;
  std::string assets = "assets";
  std::string data;                      // empty: <assets>/../data (uploaded avatars under avatars/)
  double tick_rate = 72.0;
  unsigned threads = 0;                  // 0: the number of cores
  std::string log_format = "text";       // text | json
  std::string log_level = "info";
  std::string port_file;                 // write the bound port here once listening (tests, scripts)
  // Cluster (empty redis: a single node).
  std::string redis;                     // HOST:PORT of the room directory
  std::string public_url;                // ws://host:port/ws other nodes send clients to
  std::string node_id;                   // default: hostname-port
  uint32_t lease_ms = 3000;
  // Security.
  std::string auth_secret;               // non-empty: hello must carry an HS256 JWT signed with it
  std::string allowed_origins;           // comma-separated; empty: any Origin may connect
  std::string tls_cert;                  // PEM certificate chain; with tls_key: https and wss on `port`
  std::string tls_key;                   // PEM private key of tls_cert; both or neither
  std::string avatar_worker;             // the avatar worker program; empty: beside this binary
  Limits limits;
};

struct ConfigResult {
  std::optional<Config> config;          // nullopt: stop (help printed or error)
  int exit_code = 0;                     // when config is nullopt
  std::string message;                   // the error or the help text
};

// Reads flags (argv), EMBODY_* environment variables (envp) and --config FILE.
ConfigResult parse_config(const std::vector<std::string>& args, char** envp);

std::string config_help();

}  // namespace embody::server
