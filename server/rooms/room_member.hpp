// What a room sees of a session: a member to hand snapshots and texts to. Implemented by
// session/ClientSession.
//
// Ownership rules (the reason this interface exists):
// - A room never runs session code inline. Every call here only posts to the session's own
//   strand (or, for offer_snapshot, swaps a lock-free slot and posts a wake-up), so a room can
//   call it while iterating its members, and nothing a session does can change the room's
//   member list under the room's feet.
// - The room calls these from its own strand; the session reaches the room only by posting to it
//   (Room::request_join, Room::leave, ...): no call in either direction is a dispatch.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <embody/protocol/protocol_error.hpp>
#include "rooms/snapshot_pool.hpp"

namespace embody::server {

class Room;

class RoomMember {
 public:
  virtual ~RoomMember() = default;

  // Any thread: false once the session has decided to close (or has closed). A room adds a
  // member only while this is true.
  virtual bool alive() const = 0;
  // A control message for the client from room `from` (shared: a broadcast encodes once). A
  // session drops the texts and snapshots of a room it has left.
  virtual void post_text(uint64_t from_room, std::shared_ptr<const std::string> text) = 0;
  // The newest snapshot (latest wins; SnapshotRef::origin() says which room). Once per member
  // per tick: must not allocate or block.
  virtual void offer_snapshot(SnapshotRef snapshot) = 0;
  // The answer to request_join(..., ticket): added (with the welcome to send) or refused.
  virtual void post_joined(std::shared_ptr<Room> room, uint64_t ticket, std::string welcome) = 0;
  virtual void post_join_refused(uint64_t ticket, protocol::Error error) = 0;
  // The room now lives on another node (its cluster lease was taken): go there.
  virtual void post_redirect(uint64_t from_room, std::string url) = 0;
};

}  // namespace embody::server
