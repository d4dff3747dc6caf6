// The voice path of a room tick without sockets: the speaker's queue (bounded, in order, never
// blocking the session), the records the tick writes behind the entries, and the slices each
// recipient is sent (everyone's voice but its own; PROTOCOL.md 4.5).
#include "rooms/snapshot_parts.hpp"
#include "rooms/voice_queue.hpp"
#include "rooms/voice_relay.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <thread>
#include <vector>

#include <embody/protocol/snapshot_frame.hpp>

namespace embody::server {
namespace {

namespace p = protocol;

std::vector<uint8_t> packet(uint32_t speaker, uint16_t seq, size_t size = 20) {
  std::vector<uint8_t> b(size);
  for (size_t i = 0; i < size; ++i) b[i] = static_cast<uint8_t>(speaker * 13 + seq + i);
  return b;
}

bool push(VoiceQueue& q, uint32_t speaker, uint16_t seq, size_t size = 20) {
  const auto data = packet(speaker, seq, size);
  return q.push(p::VoiceFrame{0, seq, 1000u + seq, data});
}

TEST(VoiceQueue, HoldsEightInOrderAndDropsTheNinth) {
  VoiceQueue q;
  for (uint16_t s = 1; s <= 8; ++s) EXPECT_TRUE(push(q, 1, s));
  EXPECT_FALSE(push(q, 1, 9));
  EXPECT_EQ(q.pending(), 8u);
  std::vector<uint16_t> seqs;
  EXPECT_EQ(q.drain([&](const VoicePacket& pk) {
    seqs.push_back(pk.seq);
    EXPECT_EQ(std::vector<uint8_t>(pk.bytes.begin(), pk.bytes.begin() + pk.length), packet(1, pk.seq));
    return true;
  }), 8u);
  EXPECT_EQ(seqs, (std::vector<uint16_t>{1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_TRUE(push(q, 1, 10));  // room again
}

TEST(VoiceQueue, ADrainThatStopsLeavesTheRestForNextTime) {
  VoiceQueue q;
  for (uint16_t s = 1; s <= 3; ++s) push(q, 1, s);
  EXPECT_EQ(q.drain([](const VoicePacket& pk) { return pk.seq < 2; }), 1u);
  EXPECT_EQ(q.pending(), 2u);
}

// One producer thread, one consumer thread (run under TSan in CI): every frame arrives once, in
// order, or was refused at the push.
TEST(VoiceQueue, OneWriterOneReaderLoseNothingSilently) {
  VoiceQueue q;
  constexpr int kFrames = 20000;
  std::atomic<int> refused{0};
  std::thread writer([&] {
    for (int i = 1; i <= kFrames; ++i)
      if (!push(q, 2, static_cast<uint16_t>(i), 1 + i % 400)) ++refused;
  });
  int taken = 0;
  uint16_t last = 0;
  bool in_order = true, intact = true;
  while (taken + refused.load() < kFrames) {
    taken += static_cast<int>(q.drain([&](const VoicePacket& pk) {
      in_order = in_order && pk.seq > last;
      intact = intact && pk.length == 1 + pk.seq % 400 && pk.bytes[0] == static_cast<uint8_t>(26 + pk.seq);
      last = pk.seq;
      return true;
    }));
  }
  writer.join();
  taken += static_cast<int>(q.drain([](const VoicePacket&) { return true; }));
  EXPECT_EQ(taken + refused.load(), kFrames);
  EXPECT_TRUE(in_order);
  EXPECT_TRUE(intact);
}

// A snapshot buffer with `entries` bytes of (fake) entries behind a real header.
SnapshotRef snapshot_buffer(SnapshotPool& pool, size_t entries, size_t voice_room) {
  SnapshotRef ref = pool.acquire(p::kSnapshotHeaderSize + entries + voice_room);
  SnapshotBuffer& b = SnapshotPool::writable(ref);
  std::fill(b.data(), b.data() + b.capacity(), 0xee);
  b.data()[0] = 2;
  b.data()[1] = 0;
  b.set_size(p::kSnapshotHeaderSize + entries);
  return ref;
}

std::vector<uint8_t> joined(const SnapshotParts& parts) {
  std::vector<uint8_t> out;
  for (const auto& part : parts.used()) out.insert(out.end(), part.begin(), part.end());
  return out;
}

struct Room3 {
  std::vector<std::unique_ptr<User>> owned;
  std::vector<User*> users;
  Room3() {
    for (uint32_t id : {11u, 12u, 13u}) {
      owned.push_back(std::make_unique<User>());
      owned.back()->id = id;
      users.push_back(owned.back().get());
    }
  }
};

TEST(VoiceRelay, EachRecipientGetsEveryoneButItself) {
  Room3 room;
  push(room.users[0]->voice, 11, 1);
  push(room.users[0]->voice, 11, 2, 504);
  push(room.users[2]->voice, 13, 7, 1);
  const size_t capacity = voice_section_capacity(room.users);
  EXPECT_GE(capacity, 3 * p::voice_record_size(p::kMaxVoicePayload));
  SnapshotPool pool;
  SnapshotRef plain = snapshot_buffer(pool, 100, capacity);
  SnapshotRef extended = snapshot_buffer(pool, 170, capacity);
  const VoiceTotals totals = append_voice_records(room.users, &SnapshotPool::writable(plain), &SnapshotPool::writable(extended));
  EXPECT_EQ(totals.frames, 3u);
  EXPECT_EQ(totals.speakers, 2u);
  EXPECT_EQ(voice_section_capacity(room.users), 0u);  // all taken

  for (const SnapshotRef* ref : {&plain, &extended}) {
    // 12 spoke not: it gets all three records; 11 only 13's; 13 only 11's two.
    for (uint32_t recipient : {11u, 12u, 13u}) {
      SCOPED_TRACE(recipient);
      const SnapshotParts parts = snapshot_parts(ref->buffer(), recipient, true);
      const auto bytes = joined(parts);
      EXPECT_EQ(bytes[1], p::kSnapshotVoiceFlag);
      // The entries are fake: walk the records behind them by hand.
      std::vector<std::pair<uint32_t, uint16_t>> records;
      for (size_t at = ref->size(); at < bytes.size();) {
        const uint32_t speaker = p::le::get_u32(bytes.data() + at);
        const uint16_t seq = p::le::get_u16(bytes.data() + at + 4);
        const uint16_t length = p::le::get_u16(bytes.data() + at + 6);
        EXPECT_EQ(std::vector<uint8_t>(bytes.begin() + at + 12, bytes.begin() + at + 12 + length), packet(speaker, seq, length));
        records.push_back({speaker, seq});
        at += p::voice_record_size(length);
      }
      std::vector<std::pair<uint32_t, uint16_t>> expected;
      if (recipient != 11) expected.insert(expected.end(), {{11, 1}, {11, 2}});
      if (recipient != 13) expected.push_back({13, 7});
      EXPECT_EQ(records, expected);
      EXPECT_EQ(parts.voice_records, expected.size());
    }
    // Without "voice": the snapshot as it is, header flag clear.
    const SnapshotParts none = snapshot_parts(ref->buffer(), 12, false);
    EXPECT_EQ(none.count, 1u);
    EXPECT_EQ(none.parts[0].size(), ref->size());
    EXPECT_EQ(none.parts[0][1], 0);
  }
}

TEST(VoiceRelay, ASpeakerAloneGetsThePlainSnapshot) {
  Room3 room;
  push(room.users[1]->voice, 12, 1);
  SnapshotPool pool;
  SnapshotRef b = snapshot_buffer(pool, 50, voice_section_capacity(room.users));
  append_voice_records(room.users, &SnapshotPool::writable(b), nullptr);
  const SnapshotParts own = snapshot_parts(b.buffer(), 12, true);
  EXPECT_EQ(own.count, 1u);
  EXPECT_EQ(own.parts[0].size(), b.size());
  EXPECT_EQ(own.voice_records, 0u);
}

TEST(VoiceRelay, WhatDoesNotFitWaitsForTheNextTick) {
  Room3 room;
  for (uint16_t s = 1; s <= 8; ++s) push(room.users[0]->voice, 11, s, 504);
  SnapshotPool pool;
  SnapshotRef b = snapshot_buffer(pool, 10, 3 * p::voice_record_size(504));  // room for three
  const VoiceTotals t = append_voice_records(room.users, &SnapshotPool::writable(b), nullptr);
  EXPECT_EQ(t.frames, 3u);
  EXPECT_EQ(room.users[0]->voice.pending(), 5u);
  EXPECT_EQ(b.buffer().voice_end(), b.size() + 3 * p::voice_record_size(504));
}

TEST(VoiceRelay, SetSizeForgetsTheLastTicksVoice) {
  Room3 room;
  push(room.users[0]->voice, 11, 1);
  SnapshotPool pool;
  SnapshotRef b = snapshot_buffer(pool, 10, 4096);
  append_voice_records(room.users, &SnapshotPool::writable(b), nullptr);
  ASSERT_EQ(b.buffer().runs().size(), 1u);
  SnapshotPool::writable(b).set_size(18);
  EXPECT_TRUE(b.buffer().runs().empty());
  EXPECT_EQ(b.buffer().voice_end(), 18u);
}

}  // namespace
}  // namespace embody::server
