// What a room and the session registry see of a WebSocket client, whatever stream it runs on
// (plain TCP or TLS). One virtual call per recipient per tick is the whole cost of not caring.
#pragma once

#include <memory>
#include <string>

#include "protocol_error.hpp"

namespace embody::server {

class Room;
class SnapshotBuffer;

class ClientSession : public std::enable_shared_from_this<ClientSession> {
 public:
  virtual ~ClientSession() = default;

  // Any thread: queue a control message (shared, so a broadcast encodes once).
  virtual void send_text(std::shared_ptr<const std::string> text) = 0;
  // Any thread (the room's tick): the newest snapshot; takes over one reference of `buffer`.
  // Must not allocate: it runs once per recipient per tick.
  virtual void offer_snapshot(SnapshotBuffer* buffer) = 0;
  // The room's strand: the join went through (welcome text) or was refused.
  virtual void joined(std::shared_ptr<Room> room, std::string welcome) = 0;
  virtual void refuse_join(protocol::Error error) = 0;
  // Any thread: a server_shutdown error, then close 1001.
  virtual void shut_down() = 0;
};

}  // namespace embody::server
