// Room name -> Room. Rooms are created on first join and dropped when their last user has left.
//
// Ownership rules: the manager owns the map (under its mutex: touched on join, leave and fencing,
// never by a tick). It calls rooms only through their posting calls, and rooms reach it only by
// posting room_emptied, so no call between the two ever runs inline in the other. The cluster
// directory reaches it through the two functions it is given (hosts, fence), from its own thread.
#pragma once

#include <boost/asio/io_context.hpp>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "rooms/room.hpp"

namespace embody::server {

struct Metrics;

class RoomManager {
 public:
  // `max_rooms`: get_or_create refuses a new room past it. `on_dropped`: a room was dropped (its
  // last user left): the cluster directory releases its lease. Runs under no lock of ours.
  RoomManager(boost::asio::io_context& ioc, Metrics& metrics, RoomSettings settings, size_t max_rooms,
              std::function<void(const std::string&)> on_dropped = {});

  // The room, created (and its tick started) when new, with one claim taken for the caller's
  // request_join; nullptr when max_rooms is reached, or when the room would be new and
  // `may_create` (if given; asked under the manager's lock, only then) says no.
  std::shared_ptr<Room> get_or_create(const std::string& name, const std::function<bool()>& may_create = {});
  // Posted by a room whose last member left: dropped if it is still empty and unclaimed.
  void room_emptied(const std::shared_ptr<Room>& room);
  // Another node owns the room now: forgotten here at once (new joins look it up again) and told
  // to send its members there. False when this node does not host it.
  bool fence(const std::string& name, const std::string& owner_url);
  bool hosts(const std::string& name) const;
  size_t size() const;
  // At exit, once the io_context has stopped: every room lets go of its members and is dropped.
  void drop_all_after_stop();

 private:
  boost::asio::io_context& ioc_;
  Metrics& metrics_;
  RoomSettings settings_;
  size_t max_rooms_;
  std::function<void(const std::string&)> on_dropped_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Room>> rooms_;
  std::vector<std::weak_ptr<Room>> fenced_;  // still held by members on their way out
};

}  // namespace embody::server
