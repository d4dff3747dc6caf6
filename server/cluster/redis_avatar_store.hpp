// The cluster's shared store of uploaded avatars, in the Redis the room directory already uses
// (avatars/shared_avatar_store.hpp says what it is for). Why Redis and not a fetch from the node that
// took the upload: every node reaches Redis already, while nodes need not reach each other (their
// public URLs are for clients, and behind NAT or in containers often do not lead back in); and an
// avatar stays wearable after the node that took it is gone.
//
// Layout: embody:avatar:<id> is a hash {name, uploaded_at, bytes}; embody:avatars a sorted set of
// the ids by upload time. The store keeps at most `max_kept` avatars (the oldest go first), so
// Redis holds at most max-uploads x max-avatar-bytes for them. Each node still keeps its own copy
// under --data and evicts it on its own (avatars/avatar_uploads).
//
// One connection, made on first use and again after a failure (at most once a second), used from
// one thread only.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "avatars/shared_avatar_store.hpp"

struct redisContext;

namespace embody::server {

class RedisAvatarStore final : public SharedAvatarStore {
 public:
  RedisAvatarStore(std::string host, uint16_t port, size_t max_kept, size_t max_bytes);
  ~RedisAvatarStore() override;
  RedisAvatarStore(const RedisAvatarStore&) = delete;
  RedisAvatarStore& operator=(const RedisAvatarStore&) = delete;

  bool put(const std::string& id, const std::string& name, int64_t uploaded_at,
           std::span<const unsigned char> bytes) override;
  std::optional<SharedAvatar> get(const std::string& id) override;

 private:
  bool connected();
  void drop_connection(const char* what);

  const std::string host_;
  const uint16_t port_;
  const size_t max_kept_;
  const size_t max_bytes_;
  redisContext* ctx_ = nullptr;
  std::chrono::steady_clock::time_point next_attempt_{};
};

}  // namespace embody::server
