// The voice frames a speaker sent since the room's last tick (PROTOCOL.md 4.5): a bounded
// single-producer, single-consumer ring. The session's strand pushes each voice frame it admits;
// the room's tick drains them all into that tick's snapshots. No lock, no allocation: the slots
// are fixed, each big enough for the largest packet.
//
// Full (the tick has not run for kCapacity frames: 160 ms of speech), a push fails and the new
// frame is dropped: the producer may not touch slots the consumer owns.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include <embody/protocol/voice_frame.hpp>

namespace embody::server {

struct VoicePacket {
  uint16_t seq = 0;
  uint16_t length = 0;
  uint32_t capture_ms = 0;
  std::array<uint8_t, protocol::kMaxVoicePayload> bytes;

  protocol::VoiceFrame frame() const { return {0, seq, capture_ms, {bytes.data(), length}}; }
};

class VoiceQueue {
 public:
  static constexpr size_t kCapacity = 8;

  // Producer (the session): false when the ring is full (the frame is dropped). The payload is
  // 1..kMaxVoicePayload bytes (decode_voice checked it).
  bool push(const protocol::VoiceFrame& f) {
    const size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == kCapacity) return false;
    VoicePacket& p = slots_[head % kCapacity];
    p.seq = f.seq;
    p.capture_ms = f.capture_ms;
    p.length = static_cast<uint16_t>(std::min(f.payload.size(), p.bytes.size()));
    std::copy_n(f.payload.begin(), p.length, p.bytes.begin());
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer (the room's tick): how many frames wait; then each in order to on_packet, which
  // returns false to stop (that packet stays for the next drain). Returns how many it took.
  size_t pending() const { return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_relaxed); }
  template <class OnPacket>
  size_t drain(OnPacket&& on_packet) {
    const size_t head = head_.load(std::memory_order_acquire);
    const size_t first = tail_.load(std::memory_order_relaxed);
    size_t tail = first;
    for (; tail != head; ++tail)
      if (!on_packet(static_cast<const VoicePacket&>(slots_[tail % kCapacity]))) break;
    tail_.store(tail, std::memory_order_release);
    return tail - first;
  }

 private:
  std::array<VoicePacket, kCapacity> slots_{};
  std::atomic<size_t> head_{0};  // the producer's: the next slot to fill
  std::atomic<size_t> tail_{0};  // the consumer's: the next slot to read
};

}  // namespace embody::server
