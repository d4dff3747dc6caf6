// Every open client session, so that shutdown can close them all with 1001. Touched on connect
// and disconnect only (a mutex is fine there); never on the tick path.
#pragma once

#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

namespace embody::server {

class ClientSession;

class SessionRegistry {
 public:
  void add(const std::shared_ptr<ClientSession>& s);
  void remove(const ClientSession* s);
  std::vector<std::shared_ptr<ClientSession>> all() const;
  size_t size() const;

 private:
  mutable std::mutex mutex_;
  std::unordered_map<const ClientSession*, std::weak_ptr<ClientSession>> sessions_;
};

}  // namespace embody::server
