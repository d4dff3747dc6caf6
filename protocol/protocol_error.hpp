// Protocol error codes: one enum, its error category ("embody.protocol"), the stable snake_case
// string each code has on the wire (`error {code, message, fatal}`), whether it ends the session,
// and the WebSocket close code that follows a fatal one. PROTOCOL.md lists the same table.
#pragma once

#include <boost/system/error_code.hpp>
#include <boost/system/result.hpp>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>

namespace embody::protocol {

enum class protocol_error : int {
  // 1-19: control message syntax and shape (parse_client_message)
  bad_json = 1,
  json_too_deep,
  json_too_large,
  not_an_object,
  unknown_type,
  missing_field,
  bad_field,
  // 20-39: session sequence and request refusals
  protocol_version = 20,
  hello_required,
  hello_timeout,
  already_joined,
  name_too_long,
  bad_room_name,
  unknown_room,
  unknown_avatar,
  room_full,
  too_many_rooms,
  too_many_connections,
  rate_limited,
  room_creation_rate,
  // 40-59: binary frames
  frame_too_large = 40,
  bad_frame_kind,
  bad_frame_size,
  pose_invalid,
  pose_rate,
  voice_invalid,
  voice_rate,
  voice_forbidden,
  // 60-79: authentication and authorisation
  token_missing = 60,
  token_malformed,
  token_bad_signature,
  token_alg_none,
  token_expired,
  room_forbidden,
  origin_forbidden,
  // 80-: the server's side
  stalled = 80,
  server_shutdown,
  server_busy,
  internal,
};

// WebSocket close codes used after a fatal error (RFC 6455 section 7.4 plus application codes).
namespace close_code {
inline constexpr uint16_t normal = 1000;
inline constexpr uint16_t going_away = 1001;
inline constexpr uint16_t protocol_error = 1002;
inline constexpr uint16_t unsupported_data = 1003;
inline constexpr uint16_t policy_violation = 1008;
inline constexpr uint16_t too_big = 1009;
inline constexpr uint16_t internal_error = 1011;
inline constexpr uint16_t try_again_later = 1013;
// Application codes mirror the HTTP status a web developer would expect (4000 + status).
inline constexpr uint16_t unauthorized = 4401;
inline constexpr uint16_t forbidden = 4403;
inline constexpr uint16_t timeout = 4408;
inline constexpr uint16_t upgrade_required = 4426;
}  // namespace close_code

struct ErrorInfo {
  protocol_error code;
  std::string_view wire;     // stable snake_case code sent in `error.code`
  bool fatal;                // true: the server closes the socket after sending the error
  uint16_t close_code;       // the close code that follows a fatal error; 0 when not fatal
  std::string_view meaning;  // one line for docs and logs
};

// The table entry of a code; every enumerator has one (a missing one fails a test).
const ErrorInfo& error_info(protocol_error e);
// Every code in enum order: for docs, tests and the metrics label set.
std::span<const ErrorInfo> all_errors();
// Wire string -> code; nullopt for a code this build does not know (a newer peer).
std::optional<protocol_error> error_from_wire(std::string_view wire);

inline std::string_view wire_code(protocol_error e) { return error_info(e).wire; }
inline bool is_fatal(protocol_error e) { return error_info(e).fatal; }
inline uint16_t close_code_for(protocol_error e) { return error_info(e).close_code; }

const boost::system::error_category& protocol_category();
inline boost::system::error_code make_error_code(protocol_error e) {
  return {static_cast<int>(e), protocol_category()};
}

// A refusal: the code plus a message that names the place ("hello.name: longer than 64 bytes").
struct Error {
  protocol_error code = protocol_error::internal;
  std::string message;

  boost::system::error_code ec() const { return make_error_code(code); }
  bool fatal() const { return is_fatal(code); }
  uint16_t close_code() const { return close_code_for(code); }
};

// Thrown by Result<T>::value() on an error (boost::system::result finds it by ADL).
class protocol_exception : public boost::system::system_error {
 public:
  explicit protocol_exception(const Error& e) : system_error(e.ec(), e.message), error_(e) {}
  const Error& error() const { return error_; }

 private:
  Error error_;
};
BOOST_NORETURN void throw_exception_from_error(const Error& e, const boost::source_location& loc);

// Every decoder returns one of these: the value or an Error; reading value() of an error throws.
template <class T>
using Result = boost::system::result<T, Error>;

inline Error make_error(protocol_error code, std::string message) {
  return Error{code, std::move(message)};
}

}  // namespace embody::protocol

namespace boost::system {
template <>
struct is_error_code_enum<embody::protocol::protocol_error> : std::true_type {};
}  // namespace boost::system
