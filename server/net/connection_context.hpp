// What a connection needs (listener, HTTP session, WebSocket connection): limits, metrics, the
// HTTP site, the connection limiter, and what the client session it may become needs.
#pragma once

#include <string>

#include "session/session_context.hpp"

namespace embody::server {

struct Limits;
struct Metrics;
struct HttpSite;
class ConnectionLimiter;

struct ConnectionContext {
  const Limits& limits;
  const std::string& allowed_origins;   // empty: any Origin may open /ws
  Metrics& metrics;
  const HttpSite& site;
  ConnectionLimiter& limiter;
  SessionContext session;
};

}  // namespace embody::server
