// Reference-counted snapshot buffers, reused across ticks. A room encodes each snapshot once into
// a buffer from its pool and hands the same buffer to every session; a buffer comes back to the
// pool when the last session has written (or replaced) it. Acquire runs on the room's strand only;
// release may run on any thread. Steady state: no allocation.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

namespace embody::server {

class SnapshotBuffer {
 public:
  explicit SnapshotBuffer(size_t capacity) : bytes_(capacity) {}
  uint8_t* data() { return bytes_.data(); }
  const uint8_t* data() const { return bytes_.data(); }
  size_t size() const { return size_; }
  size_t capacity() const { return bytes_.size(); }
  void set_size(size_t n) { size_ = n; }
  void resize_capacity(size_t n) {
    if (bytes_.size() < n) bytes_.resize(n);
  }

  void retain() { refs_.fetch_add(1, std::memory_order_relaxed); }
  void release() { refs_.fetch_sub(1, std::memory_order_acq_rel); }
  bool free() const { return refs_.load(std::memory_order_acquire) == 0; }
  // Pool only: take a free buffer.
  void claim() { refs_.store(1, std::memory_order_relaxed); }

 private:
  std::vector<uint8_t> bytes_;
  size_t size_ = 0;
  std::atomic<int> refs_{0};
};

class SnapshotPool {
 public:
  // A buffer with at least `capacity` bytes, holding one reference for the caller.
  SnapshotBuffer* acquire(size_t capacity) {
    for (auto& b : buffers_)
      if (b->free()) {
        b->claim();
        b->resize_capacity(capacity);
        return b.get();
      }
    // Every buffer is still held by slow recipients: grow (rare; bounded by one per session).
    buffers_.push_back(std::make_unique<SnapshotBuffer>(capacity));
    buffers_.back()->claim();
    return buffers_.back().get();
  }
  size_t size() const { return buffers_.size(); }

 private:
  std::vector<std::unique_ptr<SnapshotBuffer>> buffers_;
};

}  // namespace embody::server
