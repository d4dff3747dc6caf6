#include <embody/protocol/protocol_error.hpp>

#include <array>
#include <boost/throw_exception.hpp>

namespace embody::protocol {
namespace {

using E = protocol_error;
namespace cc = close_code;

// The one table. Order = enum order; wire strings never change once released.
// Non-fatal: the message (or frame) is refused and the session goes on.
constexpr std::array kErrors{
    ErrorInfo{E::bad_json, "bad_json", false, 0, "a text frame is not valid JSON (or not UTF-8)"},
    ErrorInfo{E::json_too_deep, "json_too_deep", false, 0, "JSON nesting is deeper than the limit"},
    ErrorInfo{E::json_too_large, "json_too_large", true, cc::too_big,
              "a text frame is longer than the JSON size limit"},
    ErrorInfo{E::not_an_object, "not_an_object", false, 0, "the JSON value is not an object"},
    ErrorInfo{E::unknown_type, "unknown_type", false, 0,
              "`type` names no message of this protocol"},
    ErrorInfo{E::missing_field, "missing_field", false, 0, "a required field is absent"},
    ErrorInfo{E::bad_field, "bad_field", false, 0,
              "a field has the wrong JSON type or a value out of range"},
    ErrorInfo{E::protocol_version, "protocol_version", true, cc::upgrade_required,
              "hello.protocol is not a version this server speaks"},
    ErrorInfo{E::hello_required, "hello_required", true, cc::protocol_error,
              "a message or frame arrived before hello"},
    ErrorInfo{E::hello_timeout, "hello_timeout", true, cc::timeout,
              "no hello within the handshake time"},
    ErrorInfo{E::already_joined, "already_joined", false, 0,
              "a second hello, or a join to the room the session is already in"},
    ErrorInfo{E::name_too_long, "name_too_long", false, 0, "the display name is over the limit"},
    ErrorInfo{E::bad_room_name, "bad_room_name", false, 0,
              "a room name is empty, too long or has characters outside [A-Za-z0-9._-]"},
    ErrorInfo{E::unknown_room, "unknown_room", false, 0,
              "the room does not exist and this server does not create rooms on demand"},
    ErrorInfo{E::unknown_avatar, "unknown_avatar", false, 0,
              "no avatar with that id in the catalog"},
    ErrorInfo{E::room_full, "room_full", false, 0, "the room has its maximum number of users"},
    ErrorInfo{E::too_many_rooms, "too_many_rooms", false, 0,
              "creating the room would pass the server's room limit"},
    ErrorInfo{E::too_many_connections, "too_many_connections", true, cc::try_again_later,
              "the server has its maximum number of connections"},
    ErrorInfo{E::rate_limited, "rate_limited", false, 0,
              "control messages of one kind arrive faster than their rate limit; the excess is dropped"},
    ErrorInfo{E::room_creation_rate, "room_creation_rate", false, 0,
              "creating the room would pass the rooms one address may create a minute; joining a room that exists is not limited"},
    ErrorInfo{E::frame_too_large, "frame_too_large", true, cc::too_big,
              "a WebSocket message is larger than the frame limit"},
    ErrorInfo{E::bad_frame_kind, "bad_frame_kind", true, cc::unsupported_data,
              "a binary frame's kind byte is not one a client may send"},
    ErrorInfo{E::bad_frame_size, "bad_frame_size", true, cc::protocol_error,
              "a binary frame's length does not match its kind"},
    ErrorInfo{E::pose_invalid, "pose_invalid", false, 0,
              "a pose frame has a non-finite value, an unnormalised quaternion, a position out of "
              "reach or reserved bits set; the frame is dropped"},
    ErrorInfo{E::pose_rate, "pose_rate", false, 0,
              "pose frames arrive faster than the rate limit; the excess is dropped"},
    ErrorInfo{E::voice_invalid, "voice_invalid", false, 0,
              "a voice frame is empty, over the size limit or has reserved bits set; the frame is dropped"},
    ErrorInfo{E::voice_rate, "voice_rate", false, 0,
              "voice frames arrive faster than the rate limit; the excess is dropped"},
    ErrorInfo{E::voice_forbidden, "voice_forbidden", false, 0,
              "the session may not speak (its token says \"speak\": false); its voice frames are dropped"},
    ErrorInfo{E::token_missing, "token_missing", true, cc::unauthorized,
              "the server requires a token and hello has none"},
    ErrorInfo{E::token_malformed, "token_malformed", true, cc::unauthorized,
              "the token is not a well-formed JWT"},
    ErrorInfo{E::token_bad_signature, "token_bad_signature", true, cc::unauthorized,
              "the token's signature does not verify"},
    ErrorInfo{E::token_alg_none, "token_alg_none", true, cc::unauthorized,
              "the token is unsigned (alg none) or uses an algorithm the server refuses"},
    ErrorInfo{E::token_expired, "token_expired", true, cc::unauthorized,
              "the token is expired or not yet valid"},
    ErrorInfo{E::room_forbidden, "room_forbidden", false, 0, "the token does not grant that room"},
    ErrorInfo{E::origin_forbidden, "origin_forbidden", true, cc::forbidden,
              "the page's Origin is not allowed to connect"},
    ErrorInfo{E::stalled, "stalled", true, cc::timeout,
              "the client did not drain its socket within the stall time"},
    ErrorInfo{E::server_shutdown, "server_shutdown", true, cc::going_away,
              "the server is shutting down"},
    ErrorInfo{E::server_busy, "server_busy", true, cc::try_again_later,
              "the server cannot take the request now (its room directory is overloaded); try again later"},
    ErrorInfo{E::internal, "internal", true, cc::internal_error, "a bug on the server side"},
};

class category_impl final : public boost::system::error_category {
 public:
  const char* name() const noexcept override { return "embody.protocol"; }
  std::string message(int ev) const override {
    for (const auto& e : kErrors)
      if (static_cast<int>(e.code) == ev) return std::string(e.wire);
    return "unknown embody.protocol error " + std::to_string(ev);
  }
};

}  // namespace

const ErrorInfo& error_info(protocol_error e) {
  for (const auto& info : kErrors)
    if (info.code == e) return info;
  return kErrors.back();  // an out-of-range value cast into the enum: treat as internal
}

std::span<const ErrorInfo> all_errors() { return kErrors; }

std::optional<protocol_error> error_from_wire(std::string_view wire) {
  for (const auto& info : kErrors)
    if (info.wire == wire) return info.code;
  return std::nullopt;
}

const boost::system::error_category& protocol_category() {
  static const category_impl instance;
  return instance;
}

void throw_exception_from_error(const Error& e, const boost::source_location& loc) {
  boost::throw_exception(protocol_exception(e), loc);
}

}  // namespace embody::protocol
