// What every connection shares: configuration, the avatar catalog, metrics, the rooms.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>

#include "avatar_registry.hpp"
#include "config.hpp"
#include "metrics.hpp"

namespace embody::server {

class ClusterDirectory;
class RoomManager;
class SessionRegistry;

struct ServerState {
  Config config;
  std::filesystem::path web_root;        // <assets>/web
  std::filesystem::path avatar_root;     // <assets>/avatars
  std::filesystem::path project_root;    // the folder above <assets>: protocol/js/, node_modules/
  AvatarRegistry avatars;
  Metrics metrics;
  std::unique_ptr<RoomManager> rooms;
  std::unique_ptr<SessionRegistry> sessions;
  std::unique_ptr<ClusterDirectory> cluster;   // null without --redis
  std::atomic<bool> shutting_down{false};
  std::atomic<uint32_t> next_user_id{1};
  double start_time = 0.0;               // steady clock, seconds

  ServerState();
  ~ServerState();
};

}  // namespace embody::server
