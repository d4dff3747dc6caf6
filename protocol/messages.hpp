// Control messages (JSON text frames) as plain structs, one per `type`. Fields mirror
// PROTOCOL.md "Control messages"; optional fields are std::optional; numbers that are JSON
// numbers on the wire are double unless they are ids or counts.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <embody/protocol/protocol_error.hpp>
#include <embody/protocol/wire_types.hpp>

namespace embody::protocol {

// ---- client to server ----

struct Hello {
  int protocol = 1;                  // must be 1
  std::string name;                  // display name, 1..64 UTF-8 bytes, no control characters
  std::string room;                  // room to join, 1..64 of [A-Za-z0-9._-]
  std::string avatar;                // catalog id (/api/avatars), 0..128 bytes; "" = default
  std::optional<std::string> token;  // JWT, when the server requires one
  std::optional<double> height;      // the user's standing height, metres, 0.5..2.5
  std::vector<std::string> features; // extensions asked for ("hands"); empty: the field is absent
  friend bool operator==(const Hello&, const Hello&) = default;
};

struct Join {
  std::string room;  // same rule as hello.room
  friend bool operator==(const Join&, const Join&) = default;
};

struct SetAvatar {
  std::string avatar;  // same rule as hello.avatar
  friend bool operator==(const SetAvatar&, const SetAvatar&) = default;
};

struct Calibrate {
  double height = 1.7;             // metres, 0.5..2.5
  std::optional<double> arm_span;  // metres, (0, 3]
  friend bool operator==(const Calibrate&, const Calibrate&) = default;
};

struct Ping {
  double t = 0;  // the client's clock (any finite number), echoed in pong
  friend bool operator==(const Ping&, const Ping&) = default;
};

struct Bye {
  friend bool operator==(const Bye&, const Bye&) = default;
};

// The extensions of v1: finger curls in pose frames and snapshot entries (PROTOCOL.md 4.4), and
// voice frames relayed as records in snapshots (4.5).
inline constexpr std::string_view kFeatureHands = "hands";
inline constexpr std::string_view kFeatureVoice = "voice";

using ClientMessage = std::variant<Hello, Join, SetAvatar, Calibrate, Ping, Bye>;

// ---- server to client ----

struct PeerInfo {
  uint32_t id = 0;  // server-assigned, unique per server while connected
  std::string name;
  std::string avatar;
  friend bool operator==(const PeerInfo&, const PeerInfo&) = default;
};

struct Welcome {
  int protocol = 1;
  uint32_t id = 0;  // this session's user id (its entry in snapshots)
  std::string room;
  uint32_t tick_rate = 72;      // snapshots per second
  std::vector<PeerInfo> peers;  // the others already in the room (not this session)
  std::vector<std::string> features;  // the hello.features the server accepted; empty: absent
  friend bool operator==(const Welcome&, const Welcome&) = default;
};

struct PeerJoined {
  PeerInfo peer;
  friend bool operator==(const PeerJoined&, const PeerJoined&) = default;
};

struct PeerLeft {
  uint32_t id = 0;
  friend bool operator==(const PeerLeft&, const PeerLeft&) = default;
};

struct PeerAvatar {
  uint32_t id = 0;
  std::string avatar;
  friend bool operator==(const PeerAvatar&, const PeerAvatar&) = default;
};

struct ErrorMessage {
  std::string code;     // wire_code(protocol_error); kept as text for newer codes
  std::string message;  // human readable, names the field
  bool fatal = false;   // true: a close with close_code_for(code) follows
  friend bool operator==(const ErrorMessage&, const ErrorMessage&) = default;
};

struct Pong {
  double t = 0;            // ping.t echoed
  double server_time = 0;  // server clock, milliseconds since the Unix epoch
  friend bool operator==(const Pong&, const Pong&) = default;
};

struct Redirect {
  std::string url;  // ws:// or wss:// URL of the node that owns the room
  friend bool operator==(const Redirect&, const Redirect&) = default;
};

using ServerMessage =
    std::variant<Welcome, PeerJoined, PeerLeft, PeerAvatar, ErrorMessage, Pong, Redirect>;

// The `type` string of a message ("hello", "set_avatar", "peer_joined", ...).
std::string_view type_name(const ClientMessage& m);
std::string_view type_name(const ServerMessage& m);

// The wire form of a refusal.
inline ErrorMessage to_message(const Error& e) {
  return ErrorMessage{std::string(wire_code(e.code)), e.message, e.fatal()};
}

}  // namespace embody::protocol
