// A single-writer, single-reader "latest wins" slot (a triple buffer): the writer never waits for
// the reader and the reader always gets the newest complete value. No locks, no allocation.
// Used for pose input: a session publishes each decoded pose frame, the room's tick takes the newest.
#pragma once

#include <atomic>
#include <cstdint>

namespace embody::server {

template <typename T>
class LatestValue {
 public:
  // Writer side: publish a new value (replacing one the reader has not taken yet).
  void publish(const T& value) {
    slots_[back_] = value;
    uint8_t prev = middle_.exchange(static_cast<uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
  }

  // Reader side: the newest value into `out` when one was published since the last take.
  bool take(T& out) {
    if (!(middle_.load(std::memory_order_relaxed) & kFresh)) return false;
    uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    out = slots_[front_];
    return true;
  }

 private:
  static constexpr uint8_t kFresh = 0x4;
  static constexpr uint8_t kIndex = 0x3;
  T slots_[3]{};
  uint8_t back_ = 0;                       // writer's own
  uint8_t front_ = 1;                      // reader's own
  std::atomic<uint8_t> middle_{2};         // shared: index, plus kFresh when unread
};

}  // namespace embody::server
