#include <embody/protocol/message_json.hpp>

#include <cmath>
#include <nlohmann/json.hpp>

namespace embody::protocol {
namespace {

// ordered_json keeps insertion order: `type` first, then the fields as PROTOCOL.md lists them.
using json = nlohmann::ordered_json;

// A double with no fraction is written as an integer ("72", not "72.0"), as JavaScript's
// JSON.stringify does; that keeps the C++ and browser texts identical.
json number(double v) {
  constexpr double kExact = 9007199254740992.0;  // 2^53: every integer below is exact
  if (std::isfinite(v) && std::floor(v) == v && std::fabs(v) < kExact)
    return static_cast<int64_t>(v);
  return v;
}

json typed(const char* type) { return json{{"type", type}}; }

json peer(const PeerInfo& p) { return json{{"id", p.id}, {"name", p.name}, {"avatar", p.avatar}}; }

std::string dump(const json& j) {
  // Replace invalid UTF-8 instead of throwing: strings we send come from validated input, but an
  // encoder that cannot fail is what a server wants on its error path.
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace

std::string to_json(const Hello& m) {
  json j = typed("hello");
  j["protocol"] = m.protocol;
  j["name"] = m.name;
  j["room"] = m.room;
  j["avatar"] = m.avatar;
  if (m.token) j["token"] = *m.token;
  if (m.height) j["height"] = number(*m.height);
  if (!m.features.empty()) j["features"] = m.features;
  return dump(j);
}

std::string to_json(const Join& m) {
  json j = typed("join");
  j["room"] = m.room;
  return dump(j);
}

std::string to_json(const SetAvatar& m) {
  json j = typed("set_avatar");
  j["avatar"] = m.avatar;
  return dump(j);
}

std::string to_json(const Calibrate& m) {
  json j = typed("calibrate");
  j["height"] = number(m.height);
  if (m.arm_span) j["arm_span"] = number(*m.arm_span);
  return dump(j);
}

std::string to_json(const Ping& m) {
  json j = typed("ping");
  j["t"] = number(m.t);
  return dump(j);
}

std::string to_json(const Bye&) { return dump(typed("bye")); }

std::string to_json(const ClientMessage& m) {
  return std::visit([](const auto& v) { return to_json(v); }, m);
}

std::string to_json(const Welcome& m) {
  json j = typed("welcome");
  j["protocol"] = m.protocol;
  j["id"] = m.id;
  j["room"] = m.room;
  j["tick_rate"] = m.tick_rate;
  json peers = json::array();
  for (const auto& p : m.peers) peers.push_back(peer(p));
  j["peers"] = std::move(peers);
  // Only when non-empty: a welcome to a client that asked for nothing reads as before.
  if (!m.features.empty()) j["features"] = m.features;
  return dump(j);
}

std::string to_json(const PeerJoined& m) {
  json j = typed("peer_joined");
  j["peer"] = peer(m.peer);
  return dump(j);
}

std::string to_json(const PeerLeft& m) {
  json j = typed("peer_left");
  j["id"] = m.id;
  return dump(j);
}

std::string to_json(const PeerAvatar& m) {
  json j = typed("peer_avatar");
  j["id"] = m.id;
  j["avatar"] = m.avatar;
  return dump(j);
}

std::string to_json(const ErrorMessage& m) {
  json j = typed("error");
  j["code"] = m.code;
  j["message"] = m.message;
  j["fatal"] = m.fatal;
  return dump(j);
}

std::string to_json(const Pong& m) {
  json j = typed("pong");
  j["t"] = number(m.t);
  j["server_time"] = number(m.server_time);
  return dump(j);
}

std::string to_json(const Redirect& m) {
  json j = typed("redirect");
  j["url"] = m.url;
  return dump(j);
}

std::string to_json(const ServerMessage& m) {
  return std::visit([](const auto& v) { return to_json(v); }, m);
}

std::string_view type_name(const ClientMessage& m) {
  static constexpr std::string_view names[] = {"hello",     "join", "set_avatar",
                                               "calibrate", "ping", "bye"};
  return names[m.index()];
}

std::string_view type_name(const ServerMessage& m) {
  static constexpr std::string_view names[] = {"welcome", "peer_joined", "peer_left", "peer_avatar",
                                               "error",   "pong",        "redirect"};
  return names[m.index()];
}

}  // namespace embody::protocol
