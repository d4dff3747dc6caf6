#include <embody/protocol/message_parse.hpp>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

namespace embody::protocol {
namespace {

using json = nlohmann::json;
using E = protocol_error;

// Numbers in messages read as the client wrote them: 3, not 3.0.
std::string fmt_number(double v) {
  if (std::floor(v) == v && std::fabs(v) < 1e15) return std::to_string(static_cast<int64_t>(v));
  return json(v).dump();
}

// Reads the fields of one message object; remembers the first failure only, so a caller reads
// every field straight down and checks ok() once (tinygltf-style: the error names the place).
class Fields {
 public:
  Fields(const json& object, std::string_view type) : object_(object), type_(type) {}

  bool ok() const { return !error_; }
  Error take_error() { return std::move(*error_); }

  void fail(E code, std::string_view key, std::string_view why) {
    if (error_) return;
    error_ = Error{code, std::string(type_) + "." + std::string(key) + ": " + std::string(why)};
  }

  // An error from a nested object's Fields (its message starts with its own key).
  void fail_nested(Error inner) {
    if (error_) return;
    inner.message = std::string(type_) + "." + inner.message;
    error_ = std::move(inner);
  }

  // nullptr when absent (a missing_field error when required).
  const json* find(std::string_view key, bool required) {
    auto it = object_.find(key);
    if (it == object_.end()) {
      if (required) fail(E::missing_field, key, "missing");
      return nullptr;
    }
    return &*it;
  }

  std::optional<std::string> string(std::string_view key, bool required) {
    const json* v = find(key, required);
    if (!v) return std::nullopt;
    if (!v->is_string()) {
      fail(E::bad_field, key, "expected a string");
      return std::nullopt;
    }
    return v->get<std::string>();
  }

  std::optional<double> number(std::string_view key, bool required) {
    const json* v = find(key, required);
    if (!v) return std::nullopt;
    if (!v->is_number()) {
      fail(E::bad_field, key, "expected a number");
      return std::nullopt;
    }
    return v->get<double>();
  }

  std::optional<uint32_t> u32(std::string_view key, bool required) {
    const json* v = find(key, required);
    if (!v) return std::nullopt;
    if (v->is_number_unsigned() && v->get<uint64_t>() <= UINT32_MAX) return v->get<uint32_t>();
    fail(E::bad_field, key, "expected an integer 0..4294967295");
    return std::nullopt;
  }

  std::optional<bool> boolean(std::string_view key, bool required) {
    const json* v = find(key, required);
    if (!v) return std::nullopt;
    if (!v->is_boolean()) {
      fail(E::bad_field, key, "expected true or false");
      return std::nullopt;
    }
    return v->get<bool>();
  }

  std::optional<double> number_in(std::string_view key, bool required, double lo, double hi) {
    auto v = number(key, required);
    if (v && !(*v >= lo && *v <= hi)) {
      fail(E::bad_field, key,
           fmt_number(*v) + " outside " + fmt_number(lo) + ".." + fmt_number(hi));
      return std::nullopt;
    }
    return v;
  }

 private:
  const json& object_;
  std::string_view type_;
  std::optional<Error> error_;
};

bool has_control_char(std::string_view s) {
  for (unsigned char c : s)
    if (c < 0x20 || c == 0x7f) return true;
  return false;
}

bool is_room_char(unsigned char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
         c == '_' || c == '-';
}

std::string over(size_t max) { return "longer than " + std::to_string(max) + " bytes"; }

void check_name(Fields& f, std::string_view key, const std::string& s, const ParseLimits& l) {
  if (s.empty())
    f.fail(E::bad_field, key, "empty");
  else if (s.size() > l.max_name_bytes)
    f.fail(E::name_too_long, key, over(l.max_name_bytes));
  else if (has_control_char(s))
    f.fail(E::bad_field, key, "has control characters");
}

void check_room(Fields& f, std::string_view key, const std::string& s, const ParseLimits& l) {
  if (s.empty()) return f.fail(E::bad_room_name, key, "empty");
  if (s.size() > l.max_room_bytes) return f.fail(E::bad_room_name, key, over(l.max_room_bytes));
  for (unsigned char c : s)
    if (!is_room_char(c)) return f.fail(E::bad_room_name, key, "characters outside [A-Za-z0-9._-]");
}

// hello.avatar may be "" (the server's default avatar); set_avatar.avatar may not.
void check_avatar(Fields& f, std::string_view key, const std::string& s, const ParseLimits& l,
                  bool allow_empty = false) {
  if (s.empty() && !allow_empty)
    f.fail(E::bad_field, key, "empty");
  else if (s.size() > l.max_avatar_bytes)
    f.fail(E::bad_field, key, over(l.max_avatar_bytes));
  else if (has_control_char(s))
    f.fail(E::bad_field, key, "has control characters");
}

bool is_feature_char(unsigned char c) {
  return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
}

// hello.features: at most max_features strings of 1..max_feature_bytes [a-z0-9_]. Unknown names
// are kept (the server ignores them); the error names the entry ("hello.features[2]: ...").
std::vector<std::string> parse_features(Fields& f, const ParseLimits& l) {
  std::vector<std::string> out;
  const json* v = f.find("features", false);
  if (!v) return out;
  if (!v->is_array()) return f.fail(E::bad_field, "features", "expected an array"), out;
  if (v->size() > l.max_features)
    return f.fail(E::bad_field, "features", "more than " + std::to_string(l.max_features) + " entries"), out;
  for (size_t i = 0; i < v->size() && f.ok(); ++i) {
    const json& e = (*v)[i];
    const std::string key = "features[" + std::to_string(i) + "]";
    if (!e.is_string()) return f.fail(E::bad_field, key, "expected a string"), out;
    const std::string& s = e.get_ref<const std::string&>();
    if (s.empty()) return f.fail(E::bad_field, key, "empty"), out;
    if (s.size() > l.max_feature_bytes) return f.fail(E::bad_field, key, over(l.max_feature_bytes)), out;
    if (!std::all_of(s.begin(), s.end(), [](unsigned char c) { return is_feature_char(c); }))
      return f.fail(E::bad_field, key, "characters outside [a-z0-9_]"), out;
    out.push_back(s);
  }
  return out;
}

Result<ClientMessage> parse_hello(Fields& f, const ParseLimits& l) {
  Hello m;
  // protocol first: a client of another version should hear that, not a complaint about a field
  // that its version spells differently.
  if (const json* p = f.find("protocol", true)) {
    if (!p->is_number_integer())
      f.fail(E::bad_field, "protocol", "expected an integer");
    else if (p->get<int64_t>() != kProtocolVersion)
      f.fail(E::protocol_version, "protocol",
             std::to_string(p->get<int64_t>()) + ", this server speaks 1");
  }
  if (auto v = f.string("name", true)) check_name(f, "name", m.name = std::move(*v), l);
  if (auto v = f.string("room", true)) check_room(f, "room", m.room = std::move(*v), l);
  if (auto v = f.string("avatar", true))
    check_avatar(f, "avatar", m.avatar = std::move(*v), l, true);
  if (auto v = f.string("token", false)) {
    if (v->empty())
      f.fail(E::token_malformed, "token", "empty");
    else if (v->size() > l.max_token_bytes)
      f.fail(E::token_malformed, "token", over(l.max_token_bytes));
    m.token = std::move(*v);
  }
  m.height = f.number_in("height", false, l.min_height, l.max_height);
  m.features = parse_features(f, l);
  if (!f.ok()) return f.take_error();
  return ClientMessage{std::move(m)};
}

Result<ClientMessage> parse_join(Fields& f, const ParseLimits& l) {
  Join m;
  if (auto v = f.string("room", true)) check_room(f, "room", m.room = std::move(*v), l);
  if (!f.ok()) return f.take_error();
  return ClientMessage{std::move(m)};
}

Result<ClientMessage> parse_set_avatar(Fields& f, const ParseLimits& l) {
  SetAvatar m;
  if (auto v = f.string("avatar", true)) check_avatar(f, "avatar", m.avatar = std::move(*v), l);
  if (!f.ok()) return f.take_error();
  return ClientMessage{std::move(m)};
}

Result<ClientMessage> parse_calibrate(Fields& f, const ParseLimits& l) {
  Calibrate m;
  if (auto v = f.number_in("height", true, l.min_height, l.max_height)) m.height = *v;
  if (auto v = f.number("arm_span", false)) {
    if (!(*v > 0 && *v <= l.max_arm_span))
      f.fail(E::bad_field, "arm_span",
             fmt_number(*v) + " outside (0.." + fmt_number(l.max_arm_span) + "]");
    m.arm_span = *v;
  }
  if (!f.ok()) return f.take_error();
  return ClientMessage{m};
}

Result<ClientMessage> parse_ping(Fields& f) {
  Ping m;
  if (auto v = f.number("t", true)) m.t = *v;
  if (!f.ok()) return f.take_error();
  return ClientMessage{m};
}

// Syntax, depth and object checks shared by both directions; the object lands in `out`.
std::optional<Error> parse_object(std::string_view text, size_t max_depth, json& out) {
  if (json_depth(text, max_depth) > max_depth)
    return Error{E::json_too_deep, "message: nested deeper than " + std::to_string(max_depth)};
  try {
    out = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {
    // parse_error for syntax and UTF-8, out_of_range for a number like 1e309: both bad_json.
    // what() is "[json.exception.parse_error.101] parse error at line 1, column 5: ..."; the
    // bracketed id means nothing to a client.
    std::string_view what = e.what();
    if (auto at = what.find("] "); at != std::string_view::npos) what.remove_prefix(at + 2);
    return Error{E::bad_json, "message: " + std::string(what)};
  }
  if (!out.is_object()) return Error{E::not_an_object, "message: not a JSON object"};
  return std::nullopt;
}

// The `type` of a parsed object, or an error naming it.
Result<std::string> message_type(const json& object) {
  auto it = object.find("type");
  if (it == object.end()) return Error{E::missing_field, "message.type: missing"};
  if (!it->is_string()) return Error{E::bad_field, "message.type: expected a string"};
  return it->get<std::string>();
}

std::optional<PeerInfo> parse_peer(Fields& f, std::string_view key, const json* v) {
  if (!v) return std::nullopt;
  if (!v->is_object()) {
    f.fail(E::bad_field, key, "expected an object");
    return std::nullopt;
  }
  Fields pf(*v, key);
  PeerInfo p;
  if (auto id = pf.u32("id", true)) p.id = *id;
  if (auto s = pf.string("name", true)) p.name = std::move(*s);
  if (auto s = pf.string("avatar", true)) p.avatar = std::move(*s);
  if (!pf.ok()) {
    f.fail_nested(pf.take_error());  // "welcome.peers[2].name: missing"
    return std::nullopt;
  }
  return p;
}

// welcome's fields; the caller reports f's first failure.
Welcome parse_welcome(Fields& f) {
  Welcome m;
  if (const json* p = f.find("protocol", true)) {
    if (!p->is_number_integer())
      f.fail(E::bad_field, "protocol", "expected an integer");
    else
      m.protocol = p->get<int>();
  }
  if (auto v = f.u32("id", true)) m.id = *v;
  if (auto v = f.string("room", true)) m.room = std::move(*v);
  if (auto v = f.u32("tick_rate", true)) m.tick_rate = *v;
  if (const json* peers = f.find("peers", true)) {
    if (!peers->is_array())
      f.fail(E::bad_field, "peers", "expected an array");
    else
      for (size_t i = 0; i < peers->size() && f.ok(); ++i) {
        const std::string key = "peers[" + std::to_string(i) + "]";
        if (auto p = parse_peer(f, key, &(*peers)[i])) m.peers.push_back(std::move(*p));
      }
  }
  if (const json* features = f.find("features", false)) {
    if (!features->is_array())
      f.fail(E::bad_field, "features", "expected an array");
    else
      for (size_t i = 0; i < features->size() && f.ok(); ++i) {
        const json& e = (*features)[i];
        if (!e.is_string())
          f.fail(E::bad_field, "features[" + std::to_string(i) + "]", "expected a string");
        else
          m.features.push_back(e.get<std::string>());
      }
  }
  return m;
}

}  // namespace

size_t json_depth(std::string_view text, size_t limit) {
  size_t depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"')
      in_string = true;
    else if (c == '{' || c == '[') {
      if (++depth > deepest) deepest = depth;
      if (deepest > limit) return deepest;
    } else if ((c == '}' || c == ']') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}

Result<ClientMessage> parse_client_message(std::string_view text, const ParseLimits& limits) {
  if (text.size() > limits.max_json_bytes)
    return Error{E::json_too_large, "message: " + std::to_string(text.size()) + " bytes, over " +
                                        std::to_string(limits.max_json_bytes)};
  json object;
  if (auto e = parse_object(text, limits.max_json_depth, object)) return std::move(*e);
  auto type = message_type(object);
  if (!type) return type.error();
  Fields f(object, *type);
  if (*type == "hello") return parse_hello(f, limits);
  if (*type == "join") return parse_join(f, limits);
  if (*type == "set_avatar") return parse_set_avatar(f, limits);
  if (*type == "calibrate") return parse_calibrate(f, limits);
  if (*type == "ping") return parse_ping(f);
  if (*type == "bye") return ClientMessage{Bye{}};
  // Do not echo the type: it is client text of any length.
  return Error{E::unknown_type, "message.type: not a client message of protocol 1"};
}

Result<ServerMessage> parse_server_message(std::string_view text, size_t max_depth) {
  json object;
  if (auto e = parse_object(text, max_depth, object)) return std::move(*e);
  auto type = message_type(object);
  if (!type) return type.error();
  Fields f(object, *type);
  auto done = [&](auto&& m) -> Result<ServerMessage> {
    if (!f.ok()) return f.take_error();
    return ServerMessage{std::move(m)};
  };
  if (*type == "welcome") return done(parse_welcome(f));
  if (*type == "peer_joined") {
    PeerJoined m;
    if (auto p = parse_peer(f, "peer", f.find("peer", true))) m.peer = std::move(*p);
    return done(std::move(m));
  }
  if (*type == "peer_left") {
    PeerLeft m;
    if (auto v = f.u32("id", true)) m.id = *v;
    return done(m);
  }
  if (*type == "peer_avatar") {
    PeerAvatar m;
    if (auto v = f.u32("id", true)) m.id = *v;
    if (auto v = f.string("avatar", true)) m.avatar = std::move(*v);
    return done(std::move(m));
  }
  if (*type == "error") {
    ErrorMessage m;
    if (auto v = f.string("code", true)) m.code = std::move(*v);
    if (auto v = f.string("message", true)) m.message = std::move(*v);
    if (auto v = f.boolean("fatal", true)) m.fatal = *v;
    return done(std::move(m));
  }
  if (*type == "pong") {
    Pong m;
    if (auto v = f.number("t", true)) m.t = *v;
    if (auto v = f.number("server_time", true)) m.server_time = *v;
    return done(m);
  }
  if (*type == "redirect") {
    Redirect m;
    if (auto v = f.string("url", true)) m.url = std::move(*v);
    return done(std::move(m));
  }
  return Error{E::unknown_type, "message.type: not a server message of protocol 1"};
}

}  // namespace embody::protocol
