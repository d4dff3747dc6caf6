// Where a cluster's nodes share the avatars users upload (README, "Clusters"): a node that accepts
// an upload puts its bytes here; a node asked for an avatar it does not have (a user who uploaded
// on another node and was sent here by the room directory) gets them from here, checks them and
// classifies them itself. The Redis implementation is cluster/redis_avatar_store. Both calls
// block: they run on the upload thread only (avatars/avatar_uploads), never on I/O or the tick.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace embody::server {

struct SharedAvatar {
  std::string id;                    // the content hash (the catalog id)
  std::string name;                  // its display name
  int64_t uploaded_at = 0;           // unix seconds
  std::vector<unsigned char> bytes;  // the file as uploaded
};

class SharedAvatarStore {
 public:
  virtual ~SharedAvatarStore() = default;
  // Puts an accepted upload in the store unless it is there already (then it costs one round
  // trip, not the bytes). False when the store could not be reached or refused it.
  virtual bool put(const std::string& id, const std::string& name, int64_t uploaded_at,
                   std::span<const unsigned char> bytes) = 0;
  // The avatar of that id, or nullopt (not there, or the store unreachable).
  virtual std::optional<SharedAvatar> get(const std::string& id) = 0;
};

}  // namespace embody::server
