// The work of one room tick without the networking: take each user's newest pose, solve its IK,
// and encode everyone into the room's snapshots: the plain one (44 + 4n-byte entries) and, when
// some member accepted "hands", the extended one (entries with arm stretch and hands), each user
// solved once for both. Room::tick calls it on its strand; the benchmark calls it directly. No
// allocation, no lock.
#pragma once

#include <cstdint>
#include <span>

#include <embody/protocol/snapshot_frame.hpp>
#include "rooms/user.hpp"

namespace embody::server {

struct TickTotals {
  uint64_t ik_ns = 0;
  size_t solved = 0;
};

// Where a tick writes: `plain` into a buffer of at least protocol::snapshot_capacity(n) bytes,
// `extended` of protocol::extended_snapshot_capacity(n). Either may be null (not wanted).
struct SnapshotWriters {
  protocol::SnapshotWriter* plain = nullptr;
  protocol::SnapshotWriter* extended = nullptr;
};
struct SnapshotBytes {
  std::span<const uint8_t> plain, extended;  // empty for a writer that was null
};

// Encodes the snapshots of `users` for `tick` and returns their bytes. `entry` is scratch.
SnapshotBytes build_room_snapshots(std::span<User* const> users, uint32_t tick, float dt, SnapshotWriters writers,
                                   protocol::SnapshotEntry& entry, TickTotals& totals);
// The plain snapshot alone (the benchmark's and any caller's without "hands" members).
std::span<const uint8_t> build_room_snapshot(std::span<User* const> users, uint32_t tick, float dt,
                                             protocol::SnapshotWriter& writer, protocol::SnapshotEntry& entry,
                                             TickTotals& totals);

}  // namespace embody::server
