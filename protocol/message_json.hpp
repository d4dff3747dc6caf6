// JSON text of every control message. Keys come out in a fixed order (type first) and integral
// numbers without a fraction, so the text is byte-identical to the browser codec's.
#pragma once

#include <string>

#include <embody/protocol/messages.hpp>

namespace embody::protocol {

std::string to_json(const Hello& m);
std::string to_json(const Join& m);
std::string to_json(const SetAvatar& m);
std::string to_json(const Calibrate& m);
std::string to_json(const Ping& m);
std::string to_json(const Bye& m);
std::string to_json(const ClientMessage& m);

std::string to_json(const Welcome& m);
std::string to_json(const PeerJoined& m);
std::string to_json(const PeerLeft& m);
std::string to_json(const PeerAvatar& m);
std::string to_json(const ErrorMessage& m);
std::string to_json(const Pong& m);
std::string to_json(const Redirect& m);
std::string to_json(const ServerMessage& m);

// Shorthand for the server: the `error` message of a refusal.
inline std::string to_json(const Error& e) { return to_json(to_message(e)); }

}  // namespace embody::protocol
