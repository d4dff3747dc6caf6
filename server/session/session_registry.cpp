#include "session/session_registry.hpp"

namespace embody::server {

void SessionRegistry::add(const std::shared_ptr<ClientSession>& s) {
  std::lock_guard lock(mutex_);
  sessions_[s.get()] = s;
}

void SessionRegistry::remove(const ClientSession* s) {
  std::lock_guard lock(mutex_);
  sessions_.erase(s);
}

std::vector<std::shared_ptr<ClientSession>> SessionRegistry::all() const {
  std::lock_guard lock(mutex_);
  std::vector<std::shared_ptr<ClientSession>> out;
  for (const auto& [_, w] : sessions_)
    if (auto s = w.lock()) out.push_back(std::move(s));
  return out;
}

size_t SessionRegistry::size() const {
  std::lock_guard lock(mutex_);
  return sessions_.size();
}

}  // namespace embody::server
