#include <embody/protocol/byte_io.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace embody::protocol {
namespace {

TEST(ByteIo, StoresLowByteFirst) {
  uint8_t b[4] = {};
  le::put_u16(b, 0xbeef);
  EXPECT_EQ(b[0], 0xef);
  EXPECT_EQ(b[1], 0xbe);
  le::put_u32(b, 0x01020304);
  EXPECT_EQ(b[0], 0x04);
  EXPECT_EQ(b[1], 0x03);
  EXPECT_EQ(b[2], 0x02);
  EXPECT_EQ(b[3], 0x01);
  le::put_f32(b, 1.0f);  // 0x3f800000
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[2], 0x80);
  EXPECT_EQ(b[3], 0x3f);
}

TEST(ByteIo, LoadsWhatItStores) {
  uint8_t b[9] = {};
  // Odd offsets: the loads must not assume alignment.
  le::put_u32(b + 1, 0xdeadbeef);
  EXPECT_EQ(le::get_u32(b + 1), 0xdeadbeefu);
  le::put_u16(b + 5, 65535);
  EXPECT_EQ(le::get_u16(b + 5), 65535);
  for (float v : {0.0f, -0.0f, 1.5f, -3.25e-8f, std::numeric_limits<float>::max(),
                  std::numeric_limits<float>::infinity()}) {
    le::put_f32(b + 3, v);
    const float back = le::get_f32(b + 3);
    EXPECT_EQ(std::signbit(back), std::signbit(v));
    EXPECT_EQ(back, v);
  }
  le::put_f32(b + 3, std::numeric_limits<float>::quiet_NaN());
  EXPECT_TRUE(std::isnan(le::get_f32(b + 3)));
}

}  // namespace
}  // namespace embody::protocol
