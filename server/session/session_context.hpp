// What a client session needs from the rest of the server, and nothing more: limits, the avatar
// catalog, the rooms, the cluster directory (null on a single node), metrics, the registry that
// shutdown closes sessions through, the process-wide id counter and shutdown flag, and the
// uploads (in a cluster, where an avatar uploaded on another node is fetched from), and the rate
// of rooms created per address group.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

namespace embody::server {

struct Limits;
struct Metrics;
class AvatarRegistry;
class AvatarUploads;
class RoomManager;
class ClusterDirectory;
class SessionRegistry;
class RateTable;

struct SessionContext {
  const Limits& limits;
  const std::string& auth_secret;            // empty: no tokens
  const AvatarRegistry& avatars;
  RoomManager& rooms;
  ClusterDirectory* cluster;                 // null without --redis
  Metrics& metrics;
  SessionRegistry& sessions;
  std::atomic<uint32_t>& next_user_id;
  const std::atomic<bool>& shutting_down;
  AvatarUploads* uploads = nullptr;          // null: no fetching (tests, or none wired)
  RateTable* room_creations = nullptr;       // max-rooms-per-minute per address group; null: none
};

}  // namespace embody::server
