// Reference-counted snapshot buffers, reused across ticks. A room encodes each snapshot once into
// a buffer from its pool and hands the same buffer to every member; a buffer is free again when
// the last member has written (or replaced) it.
//
// Ownership, enforced by the types:
// - A buffer counts its own references; the pool holds one on every buffer it made, a
//   SnapshotRef holds one more. Whoever drops the last reference deletes the buffer, so a buffer
//   a session still holds outlives the pool (and the room) it came from: a session can never
//   write or release freed bytes, whichever of the two goes first.
// - Outside this file only SnapshotRef (move-only) and SnapshotSlot hold buffers: no raw pointer
//   to a buffer is kept anywhere else.
// - acquire() runs on the room's strand only; a SnapshotRef may be released on any thread.
// Steady state: no allocation (a buffer is made only when every one is still held by slow
// recipients; bounded by one per member and two in flight, the plain and the extended snapshot).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include <embody/protocol/snapshot_frame.hpp>

namespace embody::server {

// The voice records of one speaker in a snapshot's voice section: [begin, end) relative to the
// section's start (PROTOCOL.md 4.5).
struct VoiceRun {
  uint32_t speaker = 0;
  uint32_t begin = 0, end = 0;
  uint32_t records = 0;
  uint32_t payload_bytes = 0;
};

class SnapshotBuffer {
 public:
  uint8_t* data() { return bytes_.data(); }
  const uint8_t* data() const { return bytes_.data(); }
  // The snapshot without voice: what a session without "voice" is sent.
  size_t size() const { return size_; }
  size_t capacity() const { return bytes_.size(); }
  void set_size(size_t n) {
    size_ = n;
    voice_end_ = n;
    runs_.clear();
  }
  // Who encoded it (its pool's owner, the room): a session drops a snapshot of a room it left.
  uint64_t origin() const { return origin_; }

  // The tick's voice records, after the entries: [size(), voice_end()), speaker by speaker (runs);
  // voice_header() is the snapshot's header with the voice flag, for the sessions that are sent
  // them. set_size() clears them. Written by the room before it hands the buffer out.
  size_t voice_end() const { return voice_end_; }
  std::span<const VoiceRun> runs() const { return runs_; }
  const uint8_t* voice_header() const { return voice_header_.data(); }
  uint8_t* voice_section() { return bytes_.data() + size_; }
  size_t voice_room() const { return bytes_.size() - size_; }
  void add_run(const VoiceRun& run) { runs_.push_back(run); }
  void finish_voice(size_t section_bytes) {
    voice_end_ = size_ + section_bytes;
    std::memcpy(voice_header_.data(), bytes_.data(), voice_header_.size());
    voice_header_[protocol::snapshot_header_offset::reserved] |= protocol::kSnapshotVoiceFlag;
  }

 private:
  friend class SnapshotPool;
  friend class SnapshotRef;
  friend class SnapshotSlot;
  SnapshotBuffer(size_t capacity, uint64_t origin) : bytes_(capacity), origin_(origin) {}

  void retain() { refs_.fetch_add(1, std::memory_order_relaxed); }
  void release() {
    if (refs_.fetch_sub(1, std::memory_order_acq_rel) == 1) delete this;
  }
  // Only the pool's own reference is left: no recipient holds it. Only the room's strand ever
  // adds a reference to a buffer in this state, so the answer cannot go stale under it.
  bool only_pool_holds() const { return refs_.load(std::memory_order_acquire) == 1; }

  std::vector<uint8_t> bytes_;
  size_t size_ = 0;
  size_t voice_end_ = 0;
  std::vector<VoiceRun> runs_;  // grows to the room's speakers once, then is reused
  std::array<uint8_t, protocol::kSnapshotHeaderSize> voice_header_{};
  uint64_t origin_;  // the serial of the room that wrote it (Room::serial)
  std::atomic<int> refs_{1};  // the pool's
};

// One reference to a buffer; releasing it (destruction, reset, move-assignment) may free it.
class SnapshotRef {
 public:
  SnapshotRef() = default;
  SnapshotRef(const SnapshotRef& other) : buffer_(other.buffer_) {
    if (buffer_) buffer_->retain();
  }
  SnapshotRef(SnapshotRef&& other) noexcept : buffer_(std::exchange(other.buffer_, nullptr)) {}
  SnapshotRef& operator=(SnapshotRef other) noexcept {
    std::swap(buffer_, other.buffer_);
    return *this;
  }
  ~SnapshotRef() { reset(); }

  void reset() {
    if (auto* b = std::exchange(buffer_, nullptr)) b->release();
  }
  explicit operator bool() const { return buffer_ != nullptr; }
  const uint8_t* data() const { return buffer_->data(); }
  size_t size() const { return buffer_->size(); }
  uint64_t origin() const { return buffer_->origin(); }
  const SnapshotBuffer& buffer() const { return *buffer_; }

 private:
  friend class SnapshotPool;
  friend class SnapshotSlot;
  explicit SnapshotRef(SnapshotBuffer* adopted) : buffer_(adopted) {}  // takes over one reference
  SnapshotBuffer* buffer_ = nullptr;
};

// Latest wins, one deep: a producer (the room's tick, any thread) offers, a consumer (the
// session's write path) takes. An offered snapshot that was not taken yet is replaced. Lock-free.
class SnapshotSlot {
 public:
  SnapshotSlot() = default;
  SnapshotSlot(const SnapshotSlot&) = delete;
  SnapshotSlot& operator=(const SnapshotSlot&) = delete;
  ~SnapshotSlot() { take(); }

  // Returns the untaken snapshot it replaced, if any (the caller lets go of it).
  SnapshotRef offer(SnapshotRef snapshot) {
    return SnapshotRef(pending_.exchange(std::exchange(snapshot.buffer_, nullptr), std::memory_order_acq_rel));
  }
  SnapshotRef take() { return SnapshotRef(pending_.exchange(nullptr, std::memory_order_acq_rel)); }

 private:
  std::atomic<SnapshotBuffer*> pending_{nullptr};
};

class SnapshotPool {
 public:
  // `origin`: stamped on every buffer (the room that owns the pool).
  explicit SnapshotPool(uint64_t origin = 0) : origin_(origin) {}
  SnapshotPool(const SnapshotPool&) = delete;
  SnapshotPool& operator=(const SnapshotPool&) = delete;
  // Gives up the pool's references: buffers no recipient holds are freed now, the others when
  // their last holder lets go.
  ~SnapshotPool() {
    for (auto* b : buffers_) b->release();
  }

  // A buffer with at least `capacity` bytes that no recipient holds, with one reference for the
  // caller. Room strand only.
  SnapshotRef acquire(size_t capacity) {
    for (auto* b : buffers_)
      if (b->only_pool_holds() && b->capacity() >= capacity) {
        b->retain();
        return SnapshotRef(b);
      }
    // Every buffer is still held by slow recipients, or too small for a grown room: a new one.
    // Too-small free buffers are dropped so that the pool stays as large as it needs to be.
    std::erase_if(buffers_, [capacity](SnapshotBuffer* b) {
      if (!b->only_pool_holds() || b->capacity() >= capacity) return false;
      b->release();
      return true;
    });
    auto* b = new SnapshotBuffer(capacity, origin_);
    buffers_.push_back(b);
    b->retain();
    return SnapshotRef(b);
  }
  size_t size() const { return buffers_.size(); }
  // The buffer behind `ref` for encoding into (the room that acquired it, before handing it out).
  static SnapshotBuffer& writable(SnapshotRef& ref) { return *ref.buffer_; }

 private:
  uint64_t origin_;  // the serial of the room that wrote it (Room::serial)
  std::vector<SnapshotBuffer*> buffers_;
};

}  // namespace embody::server
