// One room tick without the network: 25 users' newest poses taken, IK solved, one snapshot
// encoded (target: under 100 us). The users move every iteration so the solver does real work.
// BM_RoomTickVoice: the same with every user listening and some talking (PROTOCOL.md 4.5): the
// voice taken from the talkers' queues into the snapshot, and each recipient's slices of it, so
// that the cost voice adds to a tick shows beside the silent room's.
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "avatars/avatar_registry.hpp"
#include "rooms/room_snapshot.hpp"
#include "rooms/snapshot_parts.hpp"
#include "rooms/voice_relay.hpp"
#include "test_paths.hpp"

namespace {

using namespace embody;
using namespace embody::server;

// Every user's pose for `tick`: standing in a row, head and hands moving a little.
void publish_poses(const std::vector<User*>& users, uint32_t tick) {
  const float t = tick / 72.0f;
  for (size_t i = 0; i < users.size(); ++i) {
    PoseInput in;
    in.seq = static_cast<uint16_t>(tick);
    const float x = static_cast<float>(i) * 1.5f;
    in.frame.head = {true, vec3(x + 0.05f * std::sin(t), 1.6f, 0.0f), quat(1, 0, 0, 0)};
    in.frame.left = {true, vec3(x - 0.3f, 1.1f + 0.1f * std::sin(2 * t), -0.3f), quat(1, 0, 0, 0)};
    in.frame.right = {true, vec3(x + 0.3f, 1.1f + 0.1f * std::cos(2 * t), -0.3f), quat(1, 0, 0, 0)};
    in.tracked_flags = 7;
    users[i]->pose.publish(in);
  }
}

void BM_RoomTick(benchmark::State& state) {
  static std::unique_ptr<AvatarRegistry> loaded = AvatarRegistry::load(test::source_dir() / "assets" / "avatars", 20u << 20);
  static const std::vector<const Avatar*> avatars = loaded->list();
  const size_t n = static_cast<size_t>(state.range(0));
  std::vector<std::unique_ptr<User>> users;
  std::vector<User*> ptrs;
  for (size_t i = 0; i < n; ++i) {
    auto u = std::make_unique<User>();
    u->id = static_cast<uint32_t>(i + 1);
    u->avatar.store(avatars[i % avatars.size()]);
    ptrs.push_back(u.get());
    users.push_back(std::move(u));
  }
  std::vector<uint8_t> buffer(protocol::snapshot_capacity(n));
  protocol::SnapshotWriter writer(buffer);
  protocol::SnapshotEntry entry;
  TickTotals totals;
  uint32_t tick = 0;
  for (auto _ : state) {
    ++tick;
    publish_poses(ptrs, tick);
    auto bytes = build_room_snapshot(ptrs, tick, 1.0f / 72.0f, writer, entry, totals);
    benchmark::DoNotOptimize(bytes.data());
  }
  state.counters["bytes"] = static_cast<double>(protocol::snapshot_capacity(n));
  state.counters["us_per_user"] = benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate |
                                                                                benchmark::Counter::kInvert);
}
BENCHMARK(BM_RoomTick)->Arg(25)->Unit(benchmark::kMicrosecond);

void BM_RoomTickVoice(benchmark::State& state) {
  static std::unique_ptr<AvatarRegistry> loaded = AvatarRegistry::load(test::source_dir() / "assets" / "avatars", 20u << 20);
  static const std::vector<const Avatar*> avatars = loaded->list();
  const size_t n = static_cast<size_t>(state.range(0));
  const size_t talkers = static_cast<size_t>(state.range(1));
  std::vector<std::unique_ptr<User>> users;
  std::vector<User*> ptrs;
  for (size_t i = 0; i < n; ++i) {
    auto u = std::make_unique<User>();
    u->id = static_cast<uint32_t>(i + 1);
    u->wants_voice = true;
    u->avatar.store(avatars[i % avatars.size()]);
    ptrs.push_back(u.get());
    users.push_back(std::move(u));
  }
  SnapshotPool pool;
  protocol::SnapshotWriter writer;
  protocol::SnapshotEntry entry;
  TickTotals totals;
  std::array<uint8_t, 60> packet{};
  uint32_t tick = 0;
  size_t records = 0;
  for (auto _ : state) {
    ++tick;
    publish_poses(ptrs, tick);
    // A talker's 50 packets a second at 72 ticks a second: one on 50 of every 72 ticks.
    if ((tick * 50) / 72 != ((tick - 1) * 50) / 72)
      for (size_t i = 0; i < talkers; ++i)
        (void)users[i]->voice.push(protocol::VoiceFrame{0, static_cast<uint16_t>(tick), tick, packet});
    const size_t voice_room = voice_section_capacity(ptrs);
    SnapshotRef snapshot = pool.acquire(protocol::snapshot_capacity(n) + voice_room);
    SnapshotBuffer& buffer = SnapshotPool::writable(snapshot);
    writer.reset(std::span<uint8_t>(buffer.data(), buffer.capacity()));
    auto bytes = build_room_snapshot(ptrs, tick, 1.0f / 72.0f, writer, entry, totals);
    buffer.set_size(bytes.size());
    if (voice_room) append_voice_records(ptrs, &buffer, nullptr);
    for (const User* u : ptrs) {
      const SnapshotParts parts = snapshot_parts(snapshot.buffer(), u->id, true);
      records += parts.voice_records;
      benchmark::DoNotOptimize(parts.parts[0].data());
    }
  }
  state.counters["records_per_tick"] = benchmark::Counter(static_cast<double>(records), benchmark::Counter::kAvgIterations);
  state.counters["us_per_user"] = benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate |
                                                                                benchmark::Counter::kInvert);
}
BENCHMARK(BM_RoomTickVoice)->Args({25, 0})->Args({25, 6})->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
