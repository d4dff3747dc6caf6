#include <embody/protocol/message_json.hpp>

#include <gtest/gtest.h>

#include <embody/protocol/message_parse.hpp>

namespace embody::protocol {
namespace {

TEST(MessageJson, ServerMessagesExactText) {
  EXPECT_EQ(to_json(Welcome{1, 7, "lobby", 72, {{3, "Ada", "robot"}}, {}}),
            R"({"type":"welcome","protocol":1,"id":7,"room":"lobby","tick_rate":72,)"
            R"("peers":[{"id":3,"name":"Ada","avatar":"robot"}]})");
  EXPECT_EQ(to_json(Welcome{1, 7, "lobby", 72, {}, {}}),
            R"({"type":"welcome","protocol":1,"id":7,"room":"lobby","tick_rate":72,"peers":[]})");
  EXPECT_EQ(to_json(PeerJoined{{4, "Bo", "m"}}),
            R"({"type":"peer_joined","peer":{"id":4,"name":"Bo","avatar":"m"}})");
  EXPECT_EQ(to_json(PeerLeft{4}), R"({"type":"peer_left","id":4})");
  EXPECT_EQ(to_json(PeerAvatar{4, "m2"}), R"({"type":"peer_avatar","id":4,"avatar":"m2"})");
  EXPECT_EQ(to_json(Pong{5, 1765584000123.5}),
            R"({"type":"pong","t":5,"server_time":1765584000123.5})");
  EXPECT_EQ(to_json(Redirect{"ws://b:8080/ws"}), R"({"type":"redirect","url":"ws://b:8080/ws"})");
}

TEST(MessageJson, ErrorFromARefusal) {
  const Error e{protocol_error::hello_required, "join: before hello"};
  EXPECT_EQ(
      to_json(e),
      R"({"type":"error","code":"hello_required","message":"join: before hello","fatal":true})");
  EXPECT_EQ(to_json(to_message(Error{protocol_error::room_full, "join.room: full"})),
            R"({"type":"error","code":"room_full","message":"join.room: full","fatal":false})");
}

TEST(MessageJson, StringsAreEscaped) {
  EXPECT_EQ(to_json(PeerLeft{1}), R"({"type":"peer_left","id":1})");
  EXPECT_EQ(to_json(PeerAvatar{1, "a\"b\\c\n\x01"}),
            R"({"type":"peer_avatar","id":1,"avatar":"a\"b\\c\n\u0001"})");
  // Invalid UTF-8 is replaced, never thrown: the error path must not fail.
  EXPECT_EQ(to_json(ErrorMessage{"internal", "bad \xff byte", true}),
            "{\"type\":\"error\",\"code\":\"internal\",\"message\":\"bad \xEF\xBF\xBD "
            "byte\",\"fatal\":true}");
}

TEST(MessageJson, IntegralNumbersHaveNoFraction) {
  EXPECT_EQ(to_json(Ping{1000.0}), R"({"type":"ping","t":1000})");
  EXPECT_EQ(to_json(Ping{0.5}), R"({"type":"ping","t":0.5})");
  EXPECT_EQ(to_json(Calibrate{2.0, 1.75}), R"({"type":"calibrate","height":2,"arm_span":1.75})");
}

TEST(MessageJson, ClientMessagesRoundTrip) {
  const ClientMessage all[] = {
      Hello{1, "Ada", "lobby", "robot", std::nullopt, std::nullopt, {}},
      Hello{1, "Zoë 🎧", "r", "a", "x.y.z", 1.7, {}},
      Join{"studio"},
      SetAvatar{"m"},
      Calibrate{1.75, std::nullopt},
      Calibrate{1.75, 1.8},
      Ping{123.25},
      Bye{},
  };
  for (const auto& m : all) {
    const std::string text = to_json(m);
    auto back = parse_client_message(text);
    ASSERT_TRUE(back) << text << ": " << back.error().message;
    EXPECT_EQ(*back, m) << text;
    EXPECT_EQ(type_name(*back), type_name(m));
    EXPECT_NE(text.find(std::string("\"type\":\"") + std::string(type_name(m)) + "\""),
              std::string::npos);
  }
}

TEST(MessageJson, ServerMessagesRoundTrip) {
  const ServerMessage all[] = {
      Welcome{1, 9, "studio", 90, {{3, "Ada", "robot"}, {4, "Bo", "m"}}, {}},
      PeerJoined{{12, "Cy", "a"}},
      PeerLeft{12},
      PeerAvatar{12, "b"},
      ErrorMessage{"stalled", "slow", true},
      Pong{1.5, 2.5},
      Redirect{"wss://x/ws"},
  };
  for (const auto& m : all) {
    const std::string text = to_json(m);
    auto back = parse_server_message(text);
    ASSERT_TRUE(back) << text << ": " << back.error().message;
    EXPECT_EQ(*back, m) << text;
  }
}

}  // namespace
}  // namespace embody::protocol
