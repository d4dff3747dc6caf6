#include "rooms/room_manager.hpp"

#include "app/metrics.hpp"

namespace embody::server {

RoomManager::RoomManager(boost::asio::io_context& ioc, Metrics& metrics, RoomSettings settings, size_t max_rooms,
                         std::function<void(const std::string&)> on_dropped)
    : ioc_(ioc), metrics_(metrics), settings_(settings), max_rooms_(max_rooms), on_dropped_(std::move(on_dropped)) {}

std::shared_ptr<Room> RoomManager::get_or_create(const std::string& name, const std::function<bool()>& may_create) {
  std::lock_guard lock(mutex_);
  auto it = rooms_.find(name);
  if (it == rooms_.end()) {
    if (rooms_.size() >= max_rooms_) return nullptr;
    if (may_create && !may_create()) return nullptr;
    auto room = std::make_shared<Room>(ioc_, *this, metrics_, settings_, name);
    it = rooms_.emplace(name, room).first;
    metrics_.rooms.fetch_add(1, std::memory_order_relaxed);
    room->start();
  }
  it->second->claims.fetch_add(1);
  return it->second;
}

void RoomManager::room_emptied(const std::shared_ptr<Room>& room) {
  {
    std::lock_guard lock(mutex_);
    if (room->claims.load() > 0) return;  // a join is on its way: the room lives on
    auto it = rooms_.find(room->name());
    if (it == rooms_.end() || it->second != room) return;  // already dropped or fenced
    rooms_.erase(it);
    metrics_.rooms.fetch_sub(1, std::memory_order_relaxed);
  }
  if (on_dropped_) on_dropped_(room->name());
}

bool RoomManager::fence(const std::string& name, const std::string& owner_url) {
  std::shared_ptr<Room> room;
  {
    std::lock_guard lock(mutex_);
    auto it = rooms_.find(name);
    if (it == rooms_.end()) return false;
    room = std::move(it->second);
    rooms_.erase(it);
    std::erase_if(fenced_, [](const std::weak_ptr<Room>& w) { return w.expired(); });
    fenced_.push_back(room);
    metrics_.rooms.fetch_sub(1, std::memory_order_relaxed);
  }
  room->fence(owner_url);
  return true;
}

bool RoomManager::hosts(const std::string& name) const {
  std::lock_guard lock(mutex_);
  return rooms_.count(name) > 0;
}

size_t RoomManager::size() const {
  std::lock_guard lock(mutex_);
  return rooms_.size();
}

void RoomManager::drop_all_after_stop() {
  std::lock_guard lock(mutex_);
  for (auto& [name, room] : rooms_) room->drop_members_after_stop();
  rooms_.clear();
  for (auto& w : fenced_)
    if (auto room = w.lock()) room->drop_members_after_stop();
  fenced_.clear();
}

}  // namespace embody::server
