// What a client must see when the server shuts down: the server_shutdown error, then the close
// 1001 and nothing in between (no snapshot, no peer_left of the others being closed at the same
// time). Shared by the plain and the TLS shutdown tests.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>

#include "ws_test_client.hpp"

namespace embody::test {

inline void expect_shutdown_then_close_1001(WsClient& c) {
  using namespace std::chrono_literals;
  auto e = c.read_type("error", 5s);
  ASSERT_TRUE(e) << "no server_shutdown error";
  EXPECT_EQ(nlohmann::json::parse(*e)["code"], "server_shutdown");
  auto after = c.read(3s);
  EXPECT_FALSE(after) << "after server_shutdown came " << (after && after->binary ? "a binary frame" : after ? after->data : "");
  EXPECT_EQ(c.close_code(), 1001);
}

}  // namespace embody::test
