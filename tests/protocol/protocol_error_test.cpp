#include <embody/protocol/protocol_error.hpp>

#include <gtest/gtest.h>

#include <set>

namespace embody::protocol {
namespace {

TEST(ProtocolError, EveryCodeHasOneTableEntryInEnumOrder) {
  const auto all = all_errors();
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back().code, protocol_error::internal);
  std::set<std::string_view> wires;
  for (size_t i = 0; i < all.size(); ++i) {
    if (i > 0) {
      EXPECT_LT(static_cast<int>(all[i - 1].code), static_cast<int>(all[i].code));
    }
    EXPECT_EQ(&error_info(all[i].code), &all[i]) << all[i].wire;
    EXPECT_TRUE(wires.insert(all[i].wire).second) << "duplicate wire code " << all[i].wire;
    EXPECT_FALSE(all[i].meaning.empty()) << all[i].wire;
  }
}

TEST(ProtocolError, WireCodesAreSnakeCaseAndRoundTrip) {
  for (const auto& e : all_errors()) {
    for (char c : e.wire) EXPECT_TRUE((c >= 'a' && c <= 'z') || c == '_') << e.wire;
    auto back = error_from_wire(e.wire);
    ASSERT_TRUE(back.has_value()) << e.wire;
    EXPECT_EQ(*back, e.code);
  }
  EXPECT_FALSE(error_from_wire("no_such_code").has_value());
}

TEST(ProtocolError, FatalCodesHaveACloseCodeAndOthersNone) {
  for (const auto& e : all_errors()) {
    if (e.fatal) {
      EXPECT_TRUE((e.close_code >= 1001 && e.close_code <= 1014) ||
                  (e.close_code >= 4000 && e.close_code <= 4999))
          << e.wire << " " << e.close_code;
    } else {
      EXPECT_EQ(e.close_code, 0) << e.wire;
    }
  }
}

TEST(ProtocolError, CloseCodesOfTheBrief) {
  EXPECT_EQ(close_code_for(protocol_error::frame_too_large), 1009);
  EXPECT_EQ(close_code_for(protocol_error::json_too_large), 1009);
  EXPECT_EQ(close_code_for(protocol_error::hello_required), 1002);
  EXPECT_EQ(close_code_for(protocol_error::bad_frame_kind), 1003);
  EXPECT_EQ(close_code_for(protocol_error::internal), 1011);
  EXPECT_EQ(close_code_for(protocol_error::server_shutdown), 1001);
  EXPECT_EQ(close_code_for(protocol_error::token_expired), 4401);
  EXPECT_EQ(close_code_for(protocol_error::origin_forbidden), 4403);
  EXPECT_FALSE(is_fatal(protocol_error::pose_invalid));
  EXPECT_FALSE(is_fatal(protocol_error::room_full));
}

TEST(ProtocolError, ErrorCodeCategory) {
  boost::system::error_code ec = protocol_error::room_full;  // is_error_code_enum
  EXPECT_EQ(std::string(ec.category().name()), "embody.protocol");
  EXPECT_EQ(ec.message(), "room_full");
  EXPECT_EQ(ec, make_error_code(protocol_error::room_full));
  EXPECT_NE(ec, make_error_code(protocol_error::room_forbidden));
  EXPECT_TRUE(ec.failed());
}

TEST(ProtocolError, ValueOfAnErrorResultThrowsWithTheMessage) {
  Result<int> r = make_error(protocol_error::bad_field, "join.room: expected a string");
  ASSERT_FALSE(r);
  try {
    (void)r.value();
    FAIL() << "value() did not throw";
  } catch (const protocol_exception& e) {
    EXPECT_EQ(e.error().code, protocol_error::bad_field);
    EXPECT_NE(std::string(e.what()).find("join.room: expected a string"), std::string::npos);
  }
}

}  // namespace
}  // namespace embody::protocol
