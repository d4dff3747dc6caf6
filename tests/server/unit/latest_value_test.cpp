#include "rooms/latest_value.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace embody::server {
namespace {

struct Sample {
  uint64_t seq = 0;
  uint64_t check = 0;  // always ~seq: a torn read would break it
};

TEST(LatestValue, TakeSeesOnlyNewValues) {
  LatestValue<int> v;
  int out = -1;
  EXPECT_FALSE(v.take(out));
  v.publish(1);
  v.publish(2);
  ASSERT_TRUE(v.take(out));
  EXPECT_EQ(out, 2) << "latest wins: the older value is replaced";
  EXPECT_FALSE(v.take(out));
  v.publish(3);
  ASSERT_TRUE(v.take(out));
  EXPECT_EQ(out, 3);
}

// A writer and a reader on two threads: the reader never sees a torn value, and what it sees
// only moves forward (run under TSan by the tsan preset).
TEST(LatestValue, WriterAndReaderOnTwoThreads) {
  LatestValue<Sample> v;
  constexpr uint64_t kCount = 200000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (uint64_t i = 1; i <= kCount; ++i) v.publish({i, ~i});
    done = true;
  });
  uint64_t last = 0, reads = 0;
  Sample s;
  for (;;) {
    const bool finished = done.load();  // read before the take: a value published before it is seen
    if (!v.take(s)) {
      if (finished) break;
      continue;
    }
    ASSERT_EQ(s.check, ~s.seq);
    ASSERT_GT(s.seq, last);
    last = s.seq;
    ++reads;
  }
  writer.join();
  EXPECT_GT(reads, 0u);
  EXPECT_EQ(last, kCount) << "the newest value is always taken in the end";
}

}  // namespace
}  // namespace embody::server
