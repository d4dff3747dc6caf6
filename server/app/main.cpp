// embody-server: HTTP + WebSocket on one port; rooms, tick loop, broadcast.
//
// Wiring, and which thread owns what: the io_context's threads run every strand (one per
// connection, which its session shares; one per room); the cluster directory has its own thread
// (blocking Redis calls); this file builds the parts, hands each only what it needs, and on
// SIGTERM closes every session, waits for the rooms to empty, and stops.
#include <boost/asio/signal_set.hpp>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <thread>
#include <vector>

#include <unistd.h>

#include "avatars/avatar_loader.hpp"
#include "avatars/avatar_registry.hpp"
#include "avatars/avatar_uploads.hpp"
#include "app/config.hpp"
#include "app/logging.hpp"
#include "app/metrics.hpp"
#include "cluster/cluster_directory.hpp"
#include "cluster/redis_avatar_store.hpp"
#include "net/connection_limiter.hpp"
#include "net/http_routes.hpp"
#include "net/listener.hpp"
#include "net/tls_context.hpp"
#include "rooms/room_manager.hpp"
#include "session/client_session.hpp"
#include "session/rate_table.hpp"
#include "session/session_registry.hpp"

extern char** environ;

using namespace embody::server;

namespace {

// The server's io_context with execution_context::shutdown() callable. At exit it destroys the
// handlers still queued, and with them the connections and sessions they keep alive, while what
// those point at (the connection limiter, the site, rooms, metrics: main's locals) still exists.
// Left to ~io_context, that ran after those locals were gone: an HTTP connection still open at
// SIGTERM gave its slot back to a destroyed ConnectionLimiter (heap-use-after-free, ASan in CI).
class ServerIoContext : public net::io_context {
 public:
  using net::io_context::io_context;
  using net::execution_context::shutdown;
};

// The avatar worker's limits, and what its sandbox holds on this machine (a probe run, logged).
WorkerSettings worker_settings(const Config& config) {
  WorkerSettings w;
  if (!config.avatar_worker.empty()) w.program = config.avatar_worker;
  w.memory_bytes = config.limits.avatar_worker_memory_mb << 20;
  w.cpu_seconds = config.limits.avatar_worker_seconds;
  return w;
}

void log_worker_sandbox(const AvatarWorkerClient& worker) {
  const WorkerRun probe = worker.probe();
  const auto& w = worker.settings();
  if (probe.status != WorkerRun::Status::answered) {
    spdlog::error("avatar worker {}: {}; every avatar file will be refused", w.program.string(),
                  refusal_message(probe, w));
    return;
  }
  const auto& s = probe.answer->sandbox;
  auto on = [](bool b) { return b ? "on" : "off"; };
  spdlog::info("avatar worker {}: memory {} MB ({}), cpu {} s ({}), wall {:.0f} s, no files {}, landlock {}, seccomp {}{}{}",
               w.program.string(), w.memory_bytes >> 20, s.memory_limit ? "address space" : "resident, watched",
               w.cpu_seconds, on(s.cpu_limit), w.wall_seconds, on(s.no_files), on(s.landlock), on(s.seccomp),
               s.note.empty() ? "" : "; ", s.note);
  if (probe.answer->reason.find("let this process open") != std::string::npos) spdlog::warn("avatar worker: {}", probe.answer->reason);
}

// Loads and classifies every avatar once, each in a worker; logs what was refused.
std::unique_ptr<AvatarRegistry> load_avatars(const std::filesystem::path& dir, const AvatarLoader& loader, Metrics& metrics) {
  std::unique_ptr<AvatarRegistry> avatars = AvatarRegistry::load(
      dir, [&loader](const std::filesystem::path& file, const std::string& id) { return loader.load_file(file, id); },
      std::max(1u, std::min(2u, std::thread::hardware_concurrency())));
  for (const auto& r : avatars->refused()) spdlog::warn("avatar refused: {}", r.reason);
  for (const Avatar* a : avatars->list())
    spdlog::info("avatar '{}': {} joints, {} body slots, height {:.2f}", a->id, a->skeleton.joint_count(), a->bone_count,
                 a->skeleton.height);
  metrics.avatars = static_cast<int64_t>(avatars->size());
  metrics.avatars_refused = static_cast<int64_t>(avatars->refused().size());
  if (avatars->size() == 0) spdlog::warn("no avatars under {}: clients cannot join", dir.string());
  return avatars;
}

// Uploads are kept under --data (default <assets>/../data)/avatars.
UploadSettings upload_settings(const Config& config, const HttpSite& site) {
  UploadSettings s;
  const std::filesystem::path data = config.data.empty() ? site.project_root / "data" : std::filesystem::path(config.data);
  s.dir = data / "avatars";
  s.max_bytes = config.limits.max_avatar_bytes;
  s.max_uploads = config.limits.max_uploads;
  s.per_minute = config.limits.uploads_per_minute;
  return s;
}

// In a cluster, uploads are shared through the directory's Redis (cluster/redis_avatar_store.hpp
// says why there). Null on a single node; a malformed --redis is make_cluster's to report.
std::unique_ptr<SharedAvatarStore> shared_avatar_store(const Config& config) {
  std::string host;
  uint16_t port = 0;
  if (config.redis.empty() || !parse_host_port(config.redis, host, port)) return nullptr;
  return std::make_unique<RedisAvatarStore>(host, port, config.limits.max_uploads, config.limits.max_avatar_bytes);
}

// The cluster directory for --redis, or null (a single node). Exits on a malformed address.
std::unique_ptr<ClusterDirectory> make_cluster(const Config& config, uint16_t port, bool tls, Metrics& metrics) {
  if (config.redis.empty()) return nullptr;
  ClusterConfig cc;
  if (!parse_host_port(config.redis, cc.redis_host, cc.redis_port)) {
    spdlog::error("--redis '{}' is not HOST:PORT", config.redis);
    std::exit(2);
  }
  const std::string host = config.host == "0.0.0.0" || config.host == "::" ? "127.0.0.1" : config.host;
  cc.public_url = config.public_url.empty() ? (tls ? "wss://" : "ws://") + host + ":" + std::to_string(port) + "/ws"
                                            : config.public_url;
  char hostname[256] = "node";
  gethostname(hostname, sizeof hostname - 1);
  cc.node_id = config.node_id.empty() ? std::string(hostname) + "-" + std::to_string(port) : config.node_id;
  cc.lease_ms = config.lease_ms;
  metrics.redis_up = 0;
  spdlog::info("cluster: node '{}' at {}, directory redis {}", cc.node_id, cc.public_url, config.redis);
  return std::make_unique<ClusterDirectory>(cc, metrics);
}

// Written whole under a temporary name, then renamed: a reader never sees half a number.
void write_port_file(const std::string& path, uint16_t port) {
  if (path.empty()) return;
  const std::string tmp = path + ".tmp";
  if (FILE* f = std::fopen(tmp.c_str(), "w")) {
    std::fprintf(f, "%u\n", port);
    std::fclose(f);
    std::rename(tmp.c_str(), path.c_str());
  }
}

HttpSite::Health health(const std::atomic<bool>& stopping, const ClusterDirectory* cluster, const AvatarRegistry& avatars,
                        const Metrics& metrics) {
  // Degraded, not dead: without Redis a node still serves the rooms it has.
  const bool degraded = cluster && !cluster->redis_up();
  nlohmann::json j = {{"status", stopping ? "stopping" : degraded ? "degraded" : "ok"},
                      {"avatars", avatars.size()},
                      {"rooms", metrics.rooms.load()},
                      {"users", metrics.users.load()},
                      {"connections", metrics.connections.load()}};
  if (cluster) j["redis"] = cluster->redis_up() ? "up" : "down";
  return {!stopping, j.dump()};
}

void log_start(const Config& config, uint16_t port, bool tls) {
  spdlog::info("embody-server listening on {}://{}:{} ({} threads, {} Hz, tls {})", tls ? "https" : "http", config.host,
               port, config.threads, config.tick_rate, tls ? "on" : "off");
  if (tls) spdlog::info("tls on: certificate {}; https and wss only (TLS 1.2+)", config.tls_cert);
  if (config.auth_secret.empty()) spdlog::warn("no --auth-secret: anyone may join any room and upload avatars");
  else spdlog::info("tokens required: hello must carry an HS256 JWT; uploads need one with \"upload\": true");
  if (config.allowed_origins.empty()) spdlog::info("no --allowed-origins: pages from any origin may connect");
}

// TLS first: a bad certificate stops the start (before seconds of avatar loading), and it never
// falls back to plain http. False (logged) when the certificate or key cannot be used.
bool load_tls(const Config& config, Metrics& metrics, TlsSetup& tls) {
  if (config.tls_cert.empty()) return true;
  tls = make_tls_context(config.tls_cert, config.tls_key);
  if (!tls.context) {
    spdlog::error("{}", tls.error);
    return false;
  }
  metrics.tls = 1;
  return true;
}

// The files served: <assets>/web, and the folder above <assets> (protocol/js/, node_modules/).
// False (logged) when the assets folder does not exist.
bool locate_site(const std::filesystem::path& assets, HttpSite& site) {
  std::error_code ec;
  site.web_root = assets / "web";
  site.project_root = std::filesystem::canonical(assets, ec).parent_path();
  if (ec) {
    spdlog::error("assets folder '{}' not found", assets.string());
    return false;
  }
  return true;
}

// The listening socket; null (logged) when the address cannot be bound.
std::shared_ptr<Listener> open_listener(net::io_context& ioc, const Config& config, ConnectionContext& ctx, const TlsSetup& tls) {
  try {
    return std::make_shared<Listener>(ioc, tcp::endpoint(net::ip::make_address(config.host), config.port), ctx,
                                      tls.context.get());
  } catch (const std::exception& e) {
    spdlog::error("cannot listen on {}:{}: {}", config.host, config.port, e.what());
    return nullptr;
  }
}

// The cluster directory learns which rooms this node hosts and how to fence one, and starts;
// sessions reach it through ctx (set before the first accept: every session copies ctx).
void connect_cluster(ClusterDirectory& cluster, RoomManager& rooms, ConnectionContext& ctx) {
  cluster.set_local_rooms([&rooms](const std::string& room) { return rooms.hosts(room); },
                          [&rooms](const std::string& room, const std::string& url) { rooms.fence(room, url); });
  cluster.start();
  ctx.session.cluster = &cluster;
}

// SIGTERM / SIGINT: stop accepting, close every session with 1001, give them a moment to go, then
// stop the io_context (run() returns). Exit once every session has closed and every room has seen
// its users leave (and released its cluster lease), or after two seconds whatever the stragglers
// do. Lives beside the io_context until main returns: the grace timer calls back after the signal.
class GracefulStop {
 public:
  GracefulStop(net::io_context& ioc, Listener& listener, SessionRegistry& sessions, const RoomManager& rooms,
               std::atomic<bool>& shutting_down)
      : ioc_(ioc), listener_(listener), sessions_(sessions), rooms_(rooms), shutting_down_(shutting_down),
        signals_(ioc, SIGINT, SIGTERM), grace_(ioc) {
    signals_.async_wait([this](beast::error_code ec, int sig) {
      if (!ec) begin(sig);
    });
  }

 private:
  void begin(int sig) {
    spdlog::info("signal {}: closing {} sessions", sig, sessions_.size());
    shutting_down_ = true;
    listener_.stop();
    for (auto& s : sessions_.all()) s->shut_down();
    give_up_ = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    check();
  }
  void check() {
    const bool drained = sessions_.size() == 0 && rooms_.size() == 0;
    if (drained || std::chrono::steady_clock::now() > give_up_) return ioc_.stop();
    grace_.expires_after(std::chrono::milliseconds(20));
    grace_.async_wait([this](beast::error_code) { check(); });
  }

  net::io_context& ioc_;
  Listener& listener_;
  SessionRegistry& sessions_;
  const RoomManager& rooms_;
  std::atomic<bool>& shutting_down_;
  net::signal_set signals_;
  net::steady_timer grace_;
  std::chrono::steady_clock::time_point give_up_;
};

// The io_context on `threads` threads (this one included), until it is stopped.
void run_io(net::io_context& ioc, unsigned threads) {
  std::vector<std::thread> pool;
  for (unsigned i = 1; i < threads; ++i) pool.emplace_back([&] { ioc.run(); });
  ioc.run();
  for (auto& t : pool) t.join();
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = parse_config(std::vector<std::string>(argv + 1, argv + argc), environ);
  if (!parsed.config) {
    std::fputs(parsed.message.c_str(), parsed.exit_code ? stderr : stdout);
    if (parsed.exit_code) std::fputs("\n", stderr);
    return parsed.exit_code;
  }
  const Config config = *parsed.config;
  setup_logging(config.log_format, config.log_level);
  Metrics metrics;

  // 1. What does not need the network: TLS, the files served, the avatars.
  TlsSetup tls;
  if (!load_tls(config, metrics, tls)) return 2;
  const std::filesystem::path assets = config.assets;
  HttpSite site;
  if (!locate_site(assets, site)) return 2;
  const AvatarWorkerClient avatar_worker(worker_settings(config));
  log_worker_sandbox(avatar_worker);
  const AvatarLoader avatar_loader(avatar_worker, metrics,
                                   embody::worker::FileLimits{.max_bytes = config.limits.max_avatar_bytes});
  std::unique_ptr<AvatarRegistry> avatar_registry = load_avatars(assets / "avatars", avatar_loader, metrics);
  AvatarRegistry& avatars = *avatar_registry;
  AvatarUploads uploads(avatars, avatar_loader, metrics, upload_settings(config, site), shared_avatar_store(config));
  if (size_t kept = uploads.load_kept()) spdlog::info("{} uploaded avatars kept under {}", kept, uploads.settings().dir.string());
  metrics.avatars = static_cast<int64_t>(avatars.size());

  // 2. The parts, each handed only what it needs.
  ServerIoContext ioc(static_cast<int>(config.threads));
  std::atomic<bool> shutting_down{false};
  std::atomic<uint32_t> next_user_id{1};
  std::unique_ptr<ClusterDirectory> cluster;
  RoomManager rooms(ioc, metrics, RoomSettings{config.tick_rate, config.limits.max_users_per_room}, config.limits.max_rooms,
                    [&cluster](const std::string& room) {
                      if (cluster) cluster->release(room);
                    });
  SessionRegistry sessions;
  ConnectionLimiter limiter(config.limits.max_http_connections, config.limits.max_handshakes_per_ip,
                            config.limits.max_connections_per_ip, &metrics.http_connections);
  RateTable room_creations(config.limits.max_rooms_per_minute / 60.0, std::max(1.0, config.limits.max_rooms_per_minute));
  site.avatars = &avatars;
  site.uploads = &uploads;
  site.metrics = &metrics;
  site.health = [&] { return health(shutting_down, cluster.get(), avatars, metrics); };
  ConnectionContext ctx{config.limits, config.allowed_origins, metrics, site, limiter,
                        SessionContext{config.limits, config.auth_secret, avatars, rooms, nullptr, metrics, sessions,
                                       next_user_id, shutting_down, &uploads, &room_creations}};

  // 3. Listen, join the cluster (before the first accept), accept.
  std::shared_ptr<Listener> listener = open_listener(ioc, config, ctx, tls);
  if (!listener) return 1;
  cluster = make_cluster(config, listener->port(), tls.context != nullptr, metrics);
  if (cluster) connect_cluster(*cluster, rooms, ctx);
  listener->run();
  write_port_file(config.port_file, listener->port());
  log_start(config, listener->port(), tls.context != nullptr);

  // 4. Serve until SIGTERM / SIGINT, then stop in order.
  GracefulStop stop(ioc, *listener, sessions, rooms, shutting_down);
  run_io(ioc, config.threads);
  rooms.drop_all_after_stop();  // a straggler's session and room hold each other
  if (cluster) cluster->stop();
  uploads.stop();  // its last replies are posted to the io_context: before it shuts down
  ioc.shutdown();  // before main's locals go: see ServerIoContext
  spdlog::info("stopped");
  return 0;
}
