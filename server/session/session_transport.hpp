// What a session asks of the connection it runs on (net/WsConnection): bytes out, in order, and
// the close. Called on the session's strand only, which is the connection's strand.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace embody::server {

class SessionTransport {
 public:
  virtual ~SessionTransport() = default;
  // Queues a control message; sent in order, before any later snapshot. Dropped once close() was
  // called: after a close is decided nothing goes out but the close frame.
  virtual void send_text(std::shared_ptr<const std::string> text) = 0;
  // Sends the queued texts, then a close frame with `code` and `reason`.
  virtual void close(uint16_t code, std::string reason) = 0;
  // A snapshot waits in the session's slot (ClientSession::take_snapshot).
  virtual void wake() = 0;
};

}  // namespace embody::server
