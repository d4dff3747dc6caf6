// Room name -> Room. Rooms are created on first join and dropped when their last user leaves.
// The map is touched on join and leave only (a mutex is fine there); ticks never take it.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "net.hpp"

namespace embody::server {

class Room;
struct ServerState;

class RoomManager {
 public:
  RoomManager(net::io_context& ioc, ServerState& state) : ioc_(ioc), state_(state) {}

  // The room, created (and its tick started) when new; nullptr when max_rooms is reached.
  std::shared_ptr<Room> get_or_create(const std::string& name);
  // Drops the room from the map if it is still empty; its tick stops by itself.
  void remove_if_empty(const std::shared_ptr<Room>& room);
  size_t size() const;
  // Whether this node already hosts the room (then no directory look-up is needed).
  bool hosts(const std::string& name) const;
  // At exit, once the io_context has stopped: every room lets go of its members and is dropped.
  void drop_all_after_stop();

 private:
  net::io_context& ioc_;
  ServerState& state_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Room>> rooms_;
};

}  // namespace embody::server
