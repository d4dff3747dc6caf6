// The work of one room tick without the networking: take each user's newest pose, solve its IK,
// and encode everyone into one snapshot. Room::tick calls it on its strand; the benchmark calls
// it directly. No allocation, no lock.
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

// Encodes the snapshot of `users` for `tick` into `writer` (pointed at a buffer of at least
// protocol::snapshot_capacity(users.size()) bytes) and returns its bytes. `entry` is scratch.
std::span<const uint8_t> build_room_snapshot(std::span<User* const> users, uint32_t tick, float dt,
                                             protocol::SnapshotWriter& writer, protocol::SnapshotEntry& entry,
                                             TickTotals& totals);

}  // namespace embody::server
