// One room: its members, its tick at absolute deadlines, its snapshot encoded once per tick and
// handed to every member.
//
// Ownership rules:
// - Everything in a Room runs on its strand. Sessions and the manager reach it only through the
//   public calls below, each of which posts to that strand: none runs inline in the caller.
// - The room reaches its members only through RoomMember, whose calls only post (never inline),
//   and its manager only by posting RoomManager::room_emptied: so nothing can change `members_`
//   while the room iterates it. Text broadcasts iterate a copy all the same (they are rare).
// - A member is added only while its session is alive() and the session is told (post_joined)
//   after it was added; a session that closes always posts leave() to the room it asked to join,
//   after its request_join, so a room sees every join's leave and keeps no ghost.
// - The snapshot pool is the room's; buffers outlive it while sessions hold them (snapshot_pool.hpp).
#pragma once

#include <atomic>

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "rooms/room_member.hpp"
#include "rooms/snapshot_pool.hpp"
#include "rooms/user.hpp"
#include <embody/protocol/snapshot_frame.hpp>

namespace embody::server {

struct Metrics;
class RoomManager;

struct RoomSettings {
  double tick_rate = 72.0;
  size_t max_users = 64;
};

class Room : public std::enable_shared_from_this<Room> {
  static uint64_t next_serial() {
    static std::atomic<uint64_t> last{0};
    return last.fetch_add(1, std::memory_order_relaxed) + 1;
  }

 public:
  Room(boost::asio::io_context& ioc, RoomManager& manager, Metrics& metrics, RoomSettings settings, std::string name);
  const std::string& name() const { return name_; }
  // This room and no other, for as long as the process runs: what snapshots and texts carry to
  // say where they come from (an address can be a later room's once this one is freed).
  uint64_t serial() const { return serial_; }

  void start();
  // Asks to add `user` (a fresh record, see user.hpp). The member is answered with post_joined
  // (after it was added; the others get peer_joined) or post_join_refused (room_full), or
  // post_redirect when the room was fenced; nothing happens for a member no longer alive().
  void request_join(std::shared_ptr<RoomMember> member, std::shared_ptr<User> user, uint64_t ticket);
  // Removes the user if it is a member (a leave for a join that was refused, or never added, is a
  // no-op); the others get peer_left.
  void leave(uint32_t user_id);
  void announce_avatar(uint32_t user_id, std::string avatar_id);
  // The room's cluster lease went to another node: every member is sent there, and so is every
  // later join. The manager has already forgotten the room.
  void fence(std::string owner_url);
  // After the io_context has stopped (no thread runs the strand): lets go of every member, so
  // that a session and its room, which hold each other, are freed even when a leave never ran.
  void drop_members_after_stop();

  // Joins on their way to the strand (taken by RoomManager::get_or_create under its mutex), so
  // that a room is never dropped while a join is on its way to it.
  std::atomic<int> claims{0};

 private:
  struct Member {
    std::shared_ptr<RoomMember> session;
    std::shared_ptr<User> user;
  };

  void do_join(std::shared_ptr<RoomMember> member, std::shared_ptr<User> user, uint64_t ticket);
  void do_leave(uint32_t user_id);
  void schedule();
  void on_tick(boost::system::error_code ec);
  void tick(float dt);
  // A buffer for one of the tick's snapshots, with `writer` pointed at it; none when not `wanted`.
  SnapshotRef start_snapshot(bool wanted, size_t capacity, protocol::SnapshotWriter& writer);
  void count_member(const User& user, int delta);
  void broadcast_text(const std::shared_ptr<const std::string>& text, uint32_t except_id);
  void release_claim();

  boost::asio::strand<boost::asio::io_context::executor_type> strand_;
  boost::asio::steady_timer timer_;
  RoomManager& manager_;
  Metrics& metrics_;
  RoomSettings settings_;
  std::string name_;
  std::vector<Member> members_;
  std::vector<User*> user_ptrs_;        // members_' users, as the snapshot builder takes them
  // Which room wrote a snapshot or a text: a serial, never the address (a room freed and another
  // made at the same address would pass for it).
  const uint64_t serial_ = next_serial();
  SnapshotPool pool_{serial_};
  protocol::SnapshotWriter writer_;           // the plain snapshot
  protocol::SnapshotWriter extended_writer_;  // the extended one, for members that accepted "hands"
  protocol::SnapshotEntry entry_;
  size_t hands_members_ = 0;                  // members whose user wants_hands
  size_t voice_plain_members_ = 0;            // members that want voice, by the snapshot they get
  size_t voice_extended_members_ = 0;
  std::chrono::steady_clock::time_point next_deadline_;
  std::chrono::steady_clock::duration period_;
  uint32_t tick_number_ = 0;
  bool stopped_ = false;
  std::string fenced_to_;               // non-empty: fenced, the owner's URL
};

}  // namespace embody::server
