#include <embody/protocol/message_parse.hpp>

#include <gtest/gtest.h>

#include <string>

#include <embody/protocol/message_json.hpp>

namespace embody::protocol {
namespace {

const std::string kHelloHead = R"({"type":"hello","protocol":1,)";

template <class T>
T parse_as(const std::string& text, const ParseLimits& limits = {}) {
  auto r = parse_client_message(text, limits);
  EXPECT_TRUE(r) << text << " -> " << (r ? "" : r.error().message);
  if (!r) return T{};
  EXPECT_TRUE(std::holds_alternative<T>(*r)) << text;
  return std::holds_alternative<T>(*r) ? std::get<T>(*r) : T{};
}

struct Refusal {
  std::string name;
  std::string text;
  protocol_error code;
  std::string message;
};

void PrintTo(const Refusal& r, std::ostream* os) { *os << r.name; }

class ClientRefusal : public testing::TestWithParam<Refusal> {};

TEST_P(ClientRefusal, CodeAndMessageNameTheField) {
  const Refusal& c = GetParam();
  auto r = parse_client_message(c.text);
  ASSERT_FALSE(r) << c.text;
  EXPECT_EQ(wire_code(r.error().code), wire_code(c.code));
  // nlohmann's own wording after the position may change between versions: pin the position.
  if (c.code == protocol_error::bad_json) {
    EXPECT_TRUE(r.error().message.starts_with(c.message)) << r.error().message;
  } else {
    EXPECT_EQ(r.error().message, c.message);
  }
}

const std::string n65(65, 'n');
const std::string hello_ok_tail = R"("name":"n","room":"a","avatar":"b")";

INSTANTIATE_TEST_SUITE_P(
    Messages, ClientRefusal,
    testing::Values(
        Refusal{"syntax", R"({"type":"ping","t":})", protocol_error::bad_json,
                "message: parse error at line 1, column 20: "},
        Refusal{"empty", "", protocol_error::bad_json,
                "message: parse error at line 1, column 1: "},
        Refusal{"bad_utf8", "{\"type\":\"hello\",\"name\":\"\xff\"}", protocol_error::bad_json,
                "message: parse error at line 1, column 25: "},
        Refusal{"number_overflow", R"({"type":"ping","t":1e309})", protocol_error::bad_json,
                "message: number overflow parsing '1e309'"},
        Refusal{"array", "[]", protocol_error::not_an_object, "message: not a JSON object"},
        Refusal{"string", R"("hello")", protocol_error::not_an_object,
                "message: not a JSON object"},
        Refusal{"deep", R"({"type":"bye","x":[[[[[[[[]]]]]]]]})", protocol_error::json_too_deep,
                "message: nested deeper than 8"},
        Refusal{"no_type", R"({"t":1})", protocol_error::missing_field, "message.type: missing"},
        Refusal{"type_number", R"({"type":1})", protocol_error::bad_field,
                "message.type: expected a string"},
        Refusal{"unknown_type", R"({"type":"welcome"})", protocol_error::unknown_type,
                "message.type: not a client message of protocol 1"},
        Refusal{"hello_no_protocol", R"({"type":"hello",)" + hello_ok_tail + "}",
                protocol_error::missing_field, "hello.protocol: missing"},
        Refusal{"hello_protocol_2", R"({"type":"hello","protocol":2,)" + hello_ok_tail + "}",
                protocol_error::protocol_version, "hello.protocol: 2, this server speaks 1"},
        Refusal{"hello_protocol_float", R"({"type":"hello","protocol":1.5,)" + hello_ok_tail + "}",
                protocol_error::bad_field, "hello.protocol: expected an integer"},
        Refusal{"hello_no_name", kHelloHead + R"("room":"a","avatar":"b"})",
                protocol_error::missing_field, "hello.name: missing"},
        Refusal{"hello_name_number", kHelloHead + R"("name":5,"room":"a","avatar":"b"})",
                protocol_error::bad_field, "hello.name: expected a string"},
        Refusal{"hello_name_empty", kHelloHead + R"("name":"","room":"a","avatar":"b"})",
                protocol_error::bad_field, "hello.name: empty"},
        Refusal{"hello_name_long",
                kHelloHead + R"("name":")" + n65 + R"(","room":"a","avatar":"b"})",
                protocol_error::name_too_long, "hello.name: longer than 64 bytes"},
        Refusal{"hello_name_control", kHelloHead + R"("name":"a\nb","room":"a","avatar":"b"})",
                protocol_error::bad_field, "hello.name: has control characters"},
        Refusal{"hello_no_room", kHelloHead + R"("name":"n","avatar":"b"})",
                protocol_error::missing_field, "hello.room: missing"},
        Refusal{"hello_room_slash", kHelloHead + R"("name":"n","room":"a/b","avatar":"b"})",
                protocol_error::bad_room_name, "hello.room: characters outside [A-Za-z0-9._-]"},
        Refusal{"hello_room_long",
                kHelloHead + R"("name":"n","room":")" + std::string(65, 'r') + R"(","avatar":"b"})",
                protocol_error::bad_room_name, "hello.room: longer than 64 bytes"},
        Refusal{"hello_no_avatar", kHelloHead + R"("name":"n","room":"a"})",
                protocol_error::missing_field, "hello.avatar: missing"},
        Refusal{
            "hello_avatar_long",
            kHelloHead + R"("name":"n","room":"a","avatar":")" + std::string(129, 'v') + R"("})",
            protocol_error::bad_field, "hello.avatar: longer than 128 bytes"},
        Refusal{"hello_token_number", kHelloHead + hello_ok_tail + R"(,"token":1})",
                protocol_error::bad_field, "hello.token: expected a string"},
        Refusal{"hello_token_empty", kHelloHead + hello_ok_tail + R"(,"token":""})",
                protocol_error::token_malformed, "hello.token: empty"},
        Refusal{"hello_height_low", kHelloHead + hello_ok_tail + R"(,"height":0.2})",
                protocol_error::bad_field, "hello.height: 0.2 outside 0.5..2.5"},
        Refusal{"hello_height_string", kHelloHead + hello_ok_tail + R"(,"height":"tall"})",
                protocol_error::bad_field, "hello.height: expected a number"},
        Refusal{"join_no_room", R"({"type":"join"})", protocol_error::missing_field,
                "join.room: missing"},
        Refusal{"join_room_empty", R"({"type":"join","room":""})", protocol_error::bad_room_name,
                "join.room: empty"},
        Refusal{"join_room_space", R"({"type":"join","room":"my room"})",
                protocol_error::bad_room_name, "join.room: characters outside [A-Za-z0-9._-]"},
        Refusal{"set_avatar_missing", R"({"type":"set_avatar"})", protocol_error::missing_field,
                "set_avatar.avatar: missing"},
        Refusal{"set_avatar_null", R"({"type":"set_avatar","avatar":null})",
                protocol_error::bad_field, "set_avatar.avatar: expected a string"},
        Refusal{"calibrate_missing", R"({"type":"calibrate","arm_span":1.7})",
                protocol_error::missing_field, "calibrate.height: missing"},
        Refusal{"calibrate_high", R"({"type":"calibrate","height":2.6})", protocol_error::bad_field,
                "calibrate.height: 2.6 outside 0.5..2.5"},
        Refusal{"calibrate_arm_span", R"({"type":"calibrate","height":1.7,"arm_span":-1})",
                protocol_error::bad_field, "calibrate.arm_span: -1 outside (0..3]"},
        Refusal{"ping_no_t", R"({"type":"ping"})", protocol_error::missing_field,
                "ping.t: missing"},
        Refusal{"ping_t_bool", R"({"type":"ping","t":true})", protocol_error::bad_field,
                "ping.t: expected a number"}),
    [](const testing::TestParamInfo<Refusal>& info) { return info.param.name; });

TEST(ParseClientMessage, HelloAllFields) {
  const auto h = parse_as<Hello>(
      R"({"type":"hello","protocol":1,"name":"Zoë","room":"lobby-1","avatar":"vrm/alicia",)"
      R"("token":"a.b.c","height":1.82,"future_field":{"x":[1]}})");
  EXPECT_EQ(h.protocol, 1);
  EXPECT_EQ(h.name, "Zoë");
  EXPECT_EQ(h.room, "lobby-1");
  EXPECT_EQ(h.avatar, "vrm/alicia");
  EXPECT_EQ(h.token, "a.b.c");
  EXPECT_EQ(h.height, 1.82);
}

TEST(ParseClientMessage, HelloEmptyAvatarMeansTheDefault) {
  EXPECT_EQ(parse_as<Hello>(kHelloHead + R"("name":"n","room":"a","avatar":""})").avatar, "");
  auto r = parse_client_message(R"({"type":"set_avatar","avatar":""})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "set_avatar.avatar: empty");
}

TEST(ParseClientMessage, HelloOptionalFieldsAbsent) {
  const auto h = parse_as<Hello>(kHelloHead + hello_ok_tail + "}");
  EXPECT_FALSE(h.token);
  EXPECT_FALSE(h.height);
}

TEST(ParseClientMessage, NameLimitCountsBytesNotCharacters) {
  std::string name;
  for (int i = 0; i < 32; ++i) name += "ë";  // 2 bytes each: 64 bytes
  parse_as<Hello>(kHelloHead + R"("name":")" + name + R"(","room":"a","avatar":"b"})");
  auto r =
      parse_client_message(kHelloHead + R"("name":")" + name + R"(x","room":"a","avatar":"b"})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, protocol_error::name_too_long);
}

TEST(ParseClientMessage, OtherMessages) {
  EXPECT_EQ(parse_as<Join>(R"({"type":"join","room":"A.b_c-9"})").room, "A.b_c-9");
  EXPECT_EQ(parse_as<SetAvatar>(R"({"type":"set_avatar","avatar":"robot"})").avatar, "robot");
  const auto c = parse_as<Calibrate>(R"({"type":"calibrate","height":1.6,"arm_span":1.55})");
  EXPECT_EQ(c.height, 1.6);
  EXPECT_EQ(c.arm_span, 1.55);
  EXPECT_FALSE(parse_as<Calibrate>(R"({"type":"calibrate","height":2})").arm_span);
  EXPECT_EQ(parse_as<Ping>(R"({"type":"ping","t":-12.5})").t, -12.5);
  parse_as<Bye>(R"({"type":"bye"})");
  parse_as<Bye>(R"(  {"type":"bye"}  )");
}

TEST(ParseClientMessage, SizeLimitIsCheckedFirst) {
  ParseLimits limits;
  limits.max_json_bytes = 16;
  const std::string text = R"({"type":"ping","t":1})";  // 21 bytes
  auto r = parse_client_message(text, limits);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, protocol_error::json_too_large);
  EXPECT_EQ(r.error().message, "message: 21 bytes, over 16");
  EXPECT_TRUE(parse_client_message(text, ParseLimits{}));
  // Garbage over the limit is still json_too_large: the parser never runs.
  EXPECT_EQ(parse_client_message(std::string(17, '['), limits).error().code,
            protocol_error::json_too_large);
}

TEST(ParseClientMessage, DepthLimit) {
  ParseLimits limits;
  limits.max_json_depth = 3;
  EXPECT_TRUE(parse_client_message(R"({"type":"bye","x":{"y":[1]}})", limits));
  auto r = parse_client_message(R"({"type":"bye","x":{"y":[[1]]}})", limits);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, protocol_error::json_too_deep);
  EXPECT_EQ(r.error().message, "message: nested deeper than 3");
  // Brackets inside strings are not nesting.
  EXPECT_TRUE(parse_client_message(R"({"type":"bye","x":"[[[[[[\"[[[[[[["})", limits));
  // A huge bracket bomb is refused by the depth scan, not by the parser.
  EXPECT_EQ(parse_client_message(std::string(8000, '['), ParseLimits{}).error().code,
            protocol_error::json_too_deep);
}

TEST(ParseClientMessage, LimitsAreConfigurable) {
  ParseLimits limits;
  limits.max_name_bytes = 3;
  auto r = parse_client_message(kHelloHead + R"("name":"abcd","room":"a","avatar":"b"})", limits);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "hello.name: longer than 3 bytes");
  limits = {};
  limits.max_token_bytes = 4;
  r = parse_client_message(kHelloHead + hello_ok_tail + R"(,"token":"abcde"})", limits);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, protocol_error::token_malformed);
  EXPECT_EQ(r.error().message, "hello.token: longer than 4 bytes");
}

TEST(JsonDepth, Counts) {
  EXPECT_EQ(json_depth("1", 8), 0u);
  EXPECT_EQ(json_depth("{}", 8), 1u);
  EXPECT_EQ(json_depth(R"({"a":[{"b":[]}],"c":{}})", 8), 4u);
  EXPECT_EQ(json_depth(R"(["\"]\\", [1]])", 8), 2u);
  EXPECT_EQ(json_depth("[[[[[[[[[[", 3), 4u);  // stops once past the limit
}

TEST(ParseServerMessage, FieldErrorsNameThePlace) {
  auto r =
      parse_server_message(R"({"type":"welcome","protocol":1,"id":1,"room":"a","tick_rate":72,)"
                           R"("peers":[{"id":2,"name":"x","avatar":"y"},{"id":3,"avatar":"y"}]})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, protocol_error::missing_field);
  EXPECT_EQ(r.error().message, "welcome.peers[1].name: missing");
  r = parse_server_message(R"({"type":"peer_left","id":-1})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "peer_left.id: expected an integer 0..4294967295");
  r = parse_server_message(R"({"type":"error","code":"room_full","message":"m","fatal":"no"})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "error.fatal: expected true or false");
  r = parse_server_message(R"({"type":"hello"})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, protocol_error::unknown_type);
}

}  // namespace
}  // namespace embody::protocol
