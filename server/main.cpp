// embody-server: HTTP + WebSocket on one port; rooms, tick loop, broadcast.
#include <boost/asio/signal_set.hpp>
#include <cstdio>
#include <functional>
#include <spdlog/spdlog.h>
#include <thread>
#include <vector>

#include <unistd.h>

#include "cluster_directory.hpp"
#include "config.hpp"
#include "listener.hpp"
#include "logging.hpp"
#include "room_manager.hpp"
#include "server_state.hpp"
#include "session_registry.hpp"
#include "tls_context.hpp"
#include "client_session.hpp"

extern char** environ;

using namespace embody::server;

int main(int argc, char** argv) {
  auto parsed = parse_config(std::vector<std::string>(argv + 1, argv + argc), environ);
  if (!parsed.config) {
    std::fputs(parsed.message.c_str(), parsed.exit_code ? stderr : stdout);
    if (parsed.exit_code) std::fputs("\n", stderr);
    return parsed.exit_code;
  }
  ServerState state;
  state.config = *parsed.config;
  setup_logging(state.config.log_format, state.config.log_level);

  // TLS first: a bad certificate stops the start (before seconds of avatar loading), and it never
  // falls back to plain http.
  TlsSetup tls;
  if (!state.config.tls_cert.empty()) {
    tls = make_tls_context(state.config.tls_cert, state.config.tls_key);
    if (!tls.context) {
      spdlog::error("{}", tls.error);
      return 2;
    }
    state.metrics.tls = 1;
  }
  const bool use_tls = tls.context != nullptr;

  const std::filesystem::path assets = state.config.assets;
  state.web_root = assets / "web";
  state.avatar_root = assets / "avatars";
  std::error_code ec;
  state.project_root = std::filesystem::canonical(assets, ec).parent_path();
  if (ec) {
    spdlog::error("assets folder '{}' not found", assets.string());
    return 2;
  }
  state.avatars = AvatarRegistry::load(state.avatar_root, state.config.limits.max_avatar_bytes);
  for (const auto& r : state.avatars.refused()) spdlog::warn("avatar refused: {}", r.reason);
  for (const auto& a : state.avatars.avatars())
    spdlog::info("avatar '{}': {} joints, {} body slots, height {:.2f}", a->id, a->skeleton.joint_count(), a->bone_count,
                 a->skeleton.height);
  state.metrics.avatars = static_cast<int64_t>(state.avatars.avatars().size());
  state.metrics.avatars_refused = static_cast<int64_t>(state.avatars.refused().size());
  if (state.avatars.avatars().empty()) spdlog::warn("no avatars under {}: clients cannot join", state.avatar_root.string());

  net::io_context ioc(static_cast<int>(state.config.threads));
  state.rooms = std::make_unique<RoomManager>(ioc, state);
  state.sessions = std::make_unique<SessionRegistry>();

  std::shared_ptr<Listener> listener;
  try {
    listener = std::make_shared<Listener>(ioc, tcp::endpoint(net::ip::make_address(state.config.host), state.config.port),
                                          state, tls.context.get());
  } catch (const std::exception& e) {
    spdlog::error("cannot listen on {}:{}: {}", state.config.host, state.config.port, e.what());
    return 1;
  }
  listener->run();
  if (!state.config.redis.empty()) {
    ClusterConfig cc;
    if (!parse_host_port(state.config.redis, cc.redis_host, cc.redis_port)) {
      spdlog::error("--redis '{}' is not HOST:PORT", state.config.redis);
      return 2;
    }
    const std::string host = state.config.host == "0.0.0.0" || state.config.host == "::" ? "127.0.0.1" : state.config.host;
    cc.public_url = state.config.public_url.empty() ? (use_tls ? "wss://" : "ws://") + host + ":" + std::to_string(listener->port()) + "/ws"
                                                    : state.config.public_url;
    char hostname[256] = "node";
    gethostname(hostname, sizeof hostname - 1);
    cc.node_id = state.config.node_id.empty() ? std::string(hostname) + "-" + std::to_string(listener->port())
                                              : state.config.node_id;
    cc.lease_ms = state.config.lease_ms;
    state.metrics.redis_up = 0;
    state.cluster = std::make_unique<ClusterDirectory>(cc, state.metrics);
    state.cluster->start();
    spdlog::info("cluster: node '{}' at {}, directory redis {}", cc.node_id, cc.public_url, state.config.redis);
  }
  if (!state.config.port_file.empty()) {
    // Written whole under a temporary name, then renamed: a reader never sees half a number.
    const std::string tmp = state.config.port_file + ".tmp";
    if (FILE* f = std::fopen(tmp.c_str(), "w")) {
      std::fprintf(f, "%u\n", listener->port());
      std::fclose(f);
      std::rename(tmp.c_str(), state.config.port_file.c_str());
    }
  }
  spdlog::info("embody-server listening on {}://{}:{} ({} threads, {} Hz, tls {})", use_tls ? "https" : "http",
               state.config.host, listener->port(), state.config.threads, state.config.tick_rate, use_tls ? "on" : "off");
  if (use_tls) spdlog::info("tls on: certificate {}; https and wss only (TLS 1.2+)", state.config.tls_cert);
  if (state.config.auth_secret.empty()) spdlog::warn("no --auth-secret: anyone may join any room");
  else spdlog::info("tokens required: hello must carry an HS256 JWT");
  if (state.config.allowed_origins.empty()) spdlog::info("no --allowed-origins: pages from any origin may connect");

  // SIGTERM / SIGINT: stop accepting, close every session with 1001, give them a moment to go, exit 0.
  net::signal_set signals(ioc, SIGINT, SIGTERM);
  net::steady_timer grace(ioc);
  std::chrono::steady_clock::time_point give_up;
  std::function<void(beast::error_code)> check;
  signals.async_wait([&](beast::error_code ec, int sig) {
    if (ec) return;
    spdlog::info("signal {}: closing {} sessions", sig, state.sessions->size());
    state.shutting_down = true;
    listener->stop();
    for (auto& s : state.sessions->all()) s->shut_down();
    // Exit once every session has closed and every room has seen its users leave (and released
    // its cluster lease), or after two seconds whatever the stragglers do. (give_up and check
    // live beside `grace`: the timer calls back after this handler returned.)
    give_up = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    check = [&](beast::error_code) {
      const bool drained = state.sessions->size() == 0 && state.rooms->size() == 0;
      if (drained || std::chrono::steady_clock::now() > give_up) return ioc.stop();
      grace.expires_after(std::chrono::milliseconds(20));
      grace.async_wait(check);
    };
    check({});
  });

  std::vector<std::thread> threads;
  for (unsigned i = 1; i < state.config.threads; ++i) threads.emplace_back([&] { ioc.run(); });
  ioc.run();
  for (auto& t : threads) t.join();
  state.rooms->drop_all_after_stop();  // a straggler's session and room hold each other
  if (state.cluster) state.cluster->stop();
  spdlog::info("stopped");
  return 0;
}
