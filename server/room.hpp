// One room: its members, its tick at absolute deadlines, its snapshot encoded once per tick and
// handed to every member. Everything here runs on the room's strand; other threads reach it by
// posting (join, leave, avatar change), never by locking.
#pragma once

#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "net.hpp"
#include "snapshot_frame.hpp"
#include "snapshot_pool.hpp"
#include "user.hpp"

namespace embody::server {

class ClientSession;
struct ServerState;

class Room : public std::enable_shared_from_this<Room> {
 public:
  Room(net::io_context& ioc, ServerState& state, std::string name);
  const std::string& name() const { return name_; }

  void start();
  // Adds the member; on success the session gets `welcome` and the others `peer_joined`; when
  // the room is full the session gets a room_full error instead.
  void join(std::shared_ptr<ClientSession> session, std::shared_ptr<User> user);
  void leave(uint32_t user_id);
  void announce_avatar(uint32_t user_id, std::string avatar_id);
  // After the io_context has stopped (no thread runs the strand): lets go of every member, so
  // that a session and its room, which hold each other, are freed even when a leave never ran.
  void drop_members_after_stop();

  // Claims taken under the RoomManager's mutex so that a room is never dropped while a join is
  // on its way to the strand.
  std::atomic<int> claims{0};

 private:
  struct Member {
    std::shared_ptr<ClientSession> session;
    std::shared_ptr<User> user;
  };

  void schedule();
  void on_tick(beast::error_code ec);
  void tick(float dt);
  void broadcast_text(const std::shared_ptr<const std::string>& text, uint32_t except_id);

  net::strand<net::io_context::executor_type> strand_;
  net::steady_timer timer_;
  ServerState& state_;
  std::string name_;
  std::vector<Member> members_;
  std::vector<User*> user_ptrs_;        // members_' users, as the snapshot builder takes them
  SnapshotPool pool_;
  protocol::SnapshotWriter writer_;
  protocol::SnapshotEntry entry_;
  std::chrono::steady_clock::time_point next_deadline_;
  std::chrono::steady_clock::duration period_;
  uint32_t tick_number_ = 0;
  bool stopped_ = false;
};

}  // namespace embody::server
