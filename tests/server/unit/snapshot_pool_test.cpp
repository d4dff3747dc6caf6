#include "rooms/snapshot_pool.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <thread>
#include <vector>

namespace embody::server {
namespace {

SnapshotRef filled(SnapshotPool& pool, uint8_t value, size_t size = 16) {
  SnapshotRef ref = pool.acquire(size);
  SnapshotBuffer& b = SnapshotPool::writable(ref);
  std::fill(b.data(), b.data() + size, value);
  b.set_size(size);
  return ref;
}

TEST(SnapshotPool, ABufferIsReusedOnceNobodyHoldsIt) {
  SnapshotPool pool;
  const uint8_t* first;
  {
    SnapshotRef a = filled(pool, 1);
    first = a.data();
  }
  SnapshotRef b = filled(pool, 2);
  EXPECT_EQ(b.data(), first);
  EXPECT_EQ(pool.size(), 1u);
  SnapshotRef c = filled(pool, 3);  // b still held: a second buffer
  EXPECT_NE(c.data(), b.data());
  EXPECT_EQ(pool.size(), 2u);
}

TEST(SnapshotPool, ATooSmallFreeBufferIsReplacedNotOverrun) {
  SnapshotPool pool;
  { SnapshotRef a = filled(pool, 1, 8); }
  SnapshotRef big = pool.acquire(4096);
  EXPECT_GE(SnapshotPool::writable(big).capacity(), 4096u);
  EXPECT_EQ(pool.size(), 1u);
}

// The trigger of issue 13 (2.): a session kept buffers of a room's pool after the room (the pool's
// only owner) was gone, then read and released freed memory. Now a held buffer outlives its pool.
TEST(SnapshotPool, AHeldBufferOutlivesItsPool) {
  SnapshotRef held;
  {
    auto pool = std::make_unique<SnapshotPool>();
    held = filled(*pool, 7, 32);
    SnapshotRef free_one = filled(*pool, 8, 32);
  }  // the pool and its free buffer are gone
  ASSERT_TRUE(held);
  ASSERT_EQ(held.size(), 32u);
  for (size_t i = 0; i < held.size(); ++i) EXPECT_EQ(held.data()[i], 7);  // ASan: no use after free
  held.reset();                                                            // ASan/LSan: freed once, not leaked
  EXPECT_FALSE(held);
}

TEST(SnapshotSlot, LatestWinsAndReplacedBuffersGoBack) {
  SnapshotPool pool;
  SnapshotSlot slot;
  EXPECT_FALSE(slot.offer(filled(pool, 1)));
  EXPECT_TRUE(slot.offer(filled(pool, 2)));  // the first was never taken: replaced
  SnapshotRef got = slot.take();
  ASSERT_TRUE(got);
  EXPECT_EQ(got.data()[0], 2);
  EXPECT_FALSE(slot.take());
  got.reset();
  // Both buffers are free again: two more acquisitions need no third buffer.
  SnapshotRef a = pool.acquire(16), b = pool.acquire(16);
  EXPECT_EQ(pool.size(), 2u);
}

TEST(SnapshotSlot, ASlotDestroyedWithAPendingSnapshotReleasesIt) {
  SnapshotPool pool;
  {
    SnapshotSlot slot;
    slot.offer(filled(pool, 1));
  }
  SnapshotRef again = pool.acquire(16);
  EXPECT_EQ(pool.size(), 1u);
}

// One producer offering, one consumer taking, on two threads (run under TSan by the tsan preset).
TEST(SnapshotSlot, OfferAndTakeFromTwoThreads) {
  SnapshotPool pool;  // producer's own (acquire is the room strand's only)
  SnapshotSlot slot;
  std::atomic<bool> done{false};
  size_t taken = 0;
  std::thread consumer([&] {
    for (;;) {
      const bool finished = done.load();  // read before the take: the last offer is always seen
      if (SnapshotRef r = slot.take()) {
        EXPECT_EQ(r.size(), 16u);
        ++taken;
      } else if (finished) {
        return;
      }
    }
  });
  for (int i = 0; i < 20000; ++i) slot.offer(filled(pool, static_cast<uint8_t>(i)));
  done = true;
  consumer.join();
  EXPECT_GT(taken, 0u);
  EXPECT_LE(pool.size(), 4u) << "latest wins: at most the slot's, the consumer's and the producer's buffers";
}

}  // namespace
}  // namespace embody::server
