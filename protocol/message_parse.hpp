// Parsing and validation of control messages. Every refusal is an Error whose code is the wire
// code and whose message names the field ("hello.name: longer than 64 bytes").
#pragma once

#include <string_view>

#include <embody/protocol/limits.hpp>
#include <embody/protocol/messages.hpp>

namespace embody::protocol {

// Parses one text frame from a client. Checks, in order: size (json_too_large), nesting depth
// (json_too_deep, scanned before the parser runs), JSON syntax and UTF-8 (bad_json), object
// (not_an_object), `type` (missing_field / bad_field / unknown_type), then each field of that
// type (missing_field, bad_field, protocol_version, name_too_long, bad_room_name,
// token_malformed). Unknown extra fields are ignored (a newer client may send more).
Result<ClientMessage> parse_client_message(std::string_view text, const ParseLimits& limits = {});

// Parses one text frame from the server (the simulator, tests). Checks depth, syntax, shape and
// field types; does not apply the client-side length limits.
Result<ServerMessage> parse_server_message(std::string_view text, size_t max_depth = 8);

// The nesting depth of a JSON text (1 for {"a":1}), counted outside strings; stops counting and
// returns a value > limit as soon as the limit is passed. Malformed text still gets a number
// (the parser reports the syntax error afterwards).
size_t json_depth(std::string_view text, size_t limit);

}  // namespace embody::protocol
