#include "app/config.hpp"

#include <charconv>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <thread>

namespace embody::server {
namespace {

struct Option {
  const char* name;
  const char* help;
  std::function<std::string(Config&, const std::string&)> set;  // returns an error, or ""
  std::function<std::string(const Config&)> show;
};

template <typename T>
std::string parse_number(const std::string& text, T& out, T lo, T hi) {
  T v{};
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size()) return "'" + text + "' is not a number";
  if (v < lo || v > hi) return "'" + text + "' is out of range (" + std::to_string(lo) + " to " + std::to_string(hi) + ")";
  out = v;
  return "";
}

template <typename T>
Option number(const char* name, const char* help, T Config::*field, T lo, T hi) {
  return {name, help, [=](Config& c, const std::string& v) { return parse_number(v, c.*field, lo, hi); },
          [=](const Config& c) { std::ostringstream s; s << c.*field; return s.str(); }};
}

template <typename T>
Option limit(const char* name, const char* help, T Limits::*field, T lo, T hi) {
  return {name, help, [=](Config& c, const std::string& v) { return parse_number(v, c.limits.*field, lo, hi); },
          [=](const Config& c) { std::ostringstream s; s << c.limits.*field; return s.str(); }};
}

Option text(const char* name, const char* help, std::string Config::*field, std::vector<std::string> allowed = {}) {
  return {name, help,
          [=](Config& c, const std::string& v) -> std::string {
            if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), v) == allowed.end())
              return "'" + v + "' is not one of the allowed values";
            c.*field = v;
            return "";
          },
          [=](const Config& c) { return c.*field; }};
}

const std::vector<Option>& options() {
  static const std::vector<Option> all = {
      text("host", "address to listen on", &Config::host),
      number<uint16_t>("port", "TCP port for HTTP and WebSocket", &Config::port, 0, 65535),
      text("assets", "folder with avatars/ and web/", &Config::assets),
      text("data", "folder for what the server keeps: uploaded avatars under avatars/ (default: data/ beside the assets folder)", &Config::data),
      number<double>("tick-rate", "simulation and broadcast rate, Hz", &Config::tick_rate, 1.0, 240.0),
      number<unsigned>("threads", "I/O threads (0: one per core)", &Config::threads, 0, 256),
      text("log-format", "text | json", &Config::log_format, {"text", "json"}),
      text("redis", "HOST:PORT of Redis, the cluster's room directory (empty: single node)", &Config::redis),
      text("public-url", "this node's WebSocket URL for redirects (default ws://HOST:PORT/ws)", &Config::public_url),
      text("node-id", "this node's name in the cluster (default HOSTNAME-PORT)", &Config::node_id),
      number<uint32_t>("lease-ms", "node and room lease in Redis; renewed every third of it", &Config::lease_ms, 300, 600000),
      text("auth-secret", "require a JWT (HS256) signed with this secret in hello (empty: anyone may join)", &Config::auth_secret),
      text("allowed-origins", "comma-separated Origins allowed to open /ws (empty: any)", &Config::allowed_origins),
      text("tls-cert", "PEM certificate (chain) file: serve https and wss instead of http and ws (needs --tls-key)", &Config::tls_cert),
      text("tls-key", "PEM private key file of --tls-cert", &Config::tls_key),
      text("port-file", "write the bound port to this file once listening (with --port 0)", &Config::port_file),
      text("log-level", "trace | debug | info | warn | error", &Config::log_level,
           {"trace", "debug", "info", "warn", "error"}),
      limit<size_t>("max-frame-bytes", "largest WebSocket message accepted", &Limits::max_frame_bytes, 128, 1 << 20),
      limit<size_t>("max-json-bytes", "largest control message", &Limits::max_json_bytes, 64, 1 << 20),
      limit<size_t>("max-json-depth", "deepest JSON nesting in a control message", &Limits::max_json_depth, 1, 64),
      limit<size_t>("max-name-bytes", "longest user or room name", &Limits::max_name_bytes, 1, 1024),
      limit<double>("max-pose-rate", "pose frames per second a client may send", &Limits::max_pose_rate, 1.0, 10000.0),
      limit<double>("max-voice-rate", "voice frames per second a client may send (20 ms packets: 50)", &Limits::max_voice_rate, 1.0, 1000.0),
      limit<size_t>("max-users-per-room", "users in one room", &Limits::max_users_per_room, 1, 250),
      limit<size_t>("max-rooms", "rooms on this node", &Limits::max_rooms, 1, 1000000),
      limit<size_t>("max-connections", "open WebSocket connections", &Limits::max_connections, 1, 1000000),
      limit<size_t>("max-http-connections", "connections that are not WebSockets (HTTP, upgrades, TLS handshakes); past it new ones are closed at once",
                    &Limits::max_http_connections, 1, 1000000),
      limit<size_t>("max-handshakes-per-ip", "of those, connections from one address at once", &Limits::max_handshakes_per_ip, 1, 1000000),
      limit<size_t>("max-connections-per-ip", "open WebSockets from one address (an IPv6 /64 counts as one)", &Limits::max_connections_per_ip, 1, 1000000),
      limit<double>("max-rooms-per-minute", "rooms one address may create a minute (as many at once; joining a room is not counted)", &Limits::max_rooms_per_minute, 0.1, 1000000.0),
      limit<uint32_t>("stall-timeout-ms", "close a client that has not drained for this long", &Limits::stall_timeout_ms, 100, 600000),
      limit<uint32_t>("hello-timeout-ms", "time a client has to say hello", &Limits::hello_timeout_ms, 100, 600000),
      limit<uint32_t>("tls-handshake-timeout-ms", "with TLS: time a connection has to finish its handshake", &Limits::tls_handshake_timeout_ms, 100, 600000),
      limit<size_t>("max-avatar-bytes", "refuse avatar files (bundled or uploaded) larger than this", &Limits::max_avatar_bytes, 1024, size_t(1) << 32),
      limit<size_t>("max-uploads", "uploaded avatars kept; past it the oldest no one wears goes", &Limits::max_uploads, 1, 1000000),
      limit<size_t>("avatar-worker-memory", "memory one avatar worker (the process that loads a file) may use, MB", &Limits::avatar_worker_memory_mb, 32, 1 << 20),
      limit<uint32_t>("avatar-worker-seconds", "CPU time one avatar worker may use; it is killed at twice this plus a second of wall-clock time", &Limits::avatar_worker_seconds, 1, 3600),
      text("avatar-worker", "the avatar worker program (default: embody-avatar-worker beside embody-server)", &Config::avatar_worker),
      limit<double>("uploads-per-minute", "avatar uploads one address may make a minute (as many at once)", &Limits::uploads_per_minute, 0.1, 100000.0),
      limit<uint32_t>("socket-send-buffer", "kernel send buffer of a WebSocket, bytes (0: OS default)", &Limits::socket_send_buffer, 0, 64u << 20),
      limit<float>("max-tracking-radius", "refuse poses further than this from the room origin, metres", &Limits::max_tracking_radius_m, 1.0f, 100000.0f),
  };
  return all;
}

const Option* find_option(const std::string& name) {
  for (const auto& o : options())
    if (name == o.name) return &o;
  return nullptr;
}

std::string env_name(const std::string& name) {
  std::string e = "EMBODY_";
  for (char c : name) e += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return e;
}

std::string trim(const std::string& s) {
  size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// name -> value from `name = value` lines; '#' starts a comment.
std::string read_config_file(const std::string& path, std::map<std::string, std::string>& out) {
  std::ifstream in(path);
  if (!in) return "cannot read config file " + path;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
    line = trim(line);
    if (line.empty()) continue;
    auto eq = line.find('=');
    if (eq == std::string::npos) return path + ":" + std::to_string(n) + ": expected 'name = value'";
    out[trim(line.substr(0, eq))] = trim(line.substr(eq + 1));
  }
  return "";
}

}  // namespace

std::string config_help() {
  Config defaults;
  std::ostringstream s;
  s << "usage: embody-server [--NAME VALUE]... [--config FILE]\n\n"
       "Every setting is a flag, an EMBODY_* environment variable (EMBODY_TICK_RATE=72) and a\n"
       "config-file line (tick-rate = 72); flags win over the environment, the environment over the file.\n\n";
  for (const auto& o : options()) {
    std::string flag = std::string("--") + o.name;
    s << "  " << flag << std::string(flag.size() < 24 ? 24 - flag.size() : 1, ' ') << o.help << " (default "
      << o.show(defaults) << ", " << env_name(o.name) << ")\n";
  }
  s << "  --config FILE           read settings from FILE (EMBODY_CONFIG)\n"
       "  --help                  this text\n";
  return s.str();
}

ConfigResult parse_config(const std::vector<std::string>& args, char** envp) {
  std::map<std::string, std::string> from_flags, from_env, from_file;
  std::string config_file;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") return {std::nullopt, 0, config_help()};
    if (a.rfind("--", 0) != 0) return {std::nullopt, 2, "unexpected argument '" + a + "' (see --help)"};
    std::string name = a.substr(2), value;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name.resize(eq);
    } else {
      if (i + 1 >= args.size()) return {std::nullopt, 2, "--" + name + " needs a value"};
      value = args[++i];
    }
    if (name == "config") config_file = value;
    else if (!find_option(name)) return {std::nullopt, 2, "unknown option --" + name + " (see --help)"};
    else from_flags[name] = value;
  }
  for (char** e = envp; e && *e; ++e) {
    std::string kv = *e;
    auto eq = kv.find('=');
    if (eq == std::string::npos || kv.rfind("EMBODY_", 0) != 0) continue;
    std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
    if (key == "EMBODY_CONFIG") {
      if (config_file.empty()) config_file = value;
      continue;
    }
    for (const auto& o : options())
      if (env_name(o.name) == key) from_env[o.name] = value;
  }
  if (!config_file.empty())
    if (auto err = read_config_file(config_file, from_file); !err.empty()) return {std::nullopt, 2, err};
  Config c;
  for (auto* layer : {&from_file, &from_env, &from_flags})
    for (const auto& [name, value] : *layer) {
      const Option* o = find_option(name);
      if (!o) return {std::nullopt, 2, config_file + ": unknown setting '" + name + "'"};
      if (auto err = o->set(c, value); !err.empty()) return {std::nullopt, 2, name + ": " + err};
    }
  // Half a TLS setup is a mistake, not a request for plain http: refuse to start.
  if (!c.tls_cert.empty() && c.tls_key.empty())
    return {std::nullopt, 2, "tls-cert '" + c.tls_cert + "' given without tls-key (the certificate's private key)"};
  if (c.tls_cert.empty() && !c.tls_key.empty())
    return {std::nullopt, 2, "tls-key '" + c.tls_key + "' given without tls-cert (the certificate it belongs to)"};
  if (c.threads == 0) c.threads = std::max(1u, std::thread::hardware_concurrency());
  return {c, 0, ""};
}

}  // namespace embody::server
