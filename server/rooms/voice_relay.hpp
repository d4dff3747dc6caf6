// The voice part of a room tick (PROTOCOL.md 4.5): the frames each member sent since the last
// tick, moved from its VoiceQueue into the voice section of the tick's snapshot buffers, one run
// of records per speaker, so that each recipient is sent everyone's but its own
// (rooms/snapshot_parts.hpp). No allocation once the buffers have grown, no lock.
#pragma once

#include <cstddef>
#include <span>

#include "rooms/snapshot_pool.hpp"
#include "rooms/user.hpp"

namespace embody::server {

// Bytes the voice section needs for what waits now: 0 when nothing waits, else at least 4 KiB and
// a power of two, so that buffers from the pool fit tick after tick instead of growing by bytes.
size_t voice_section_capacity(std::span<User* const> users);

struct VoiceTotals {
  size_t frames = 0;    // moved into the snapshots
  size_t speakers = 0;  // users with at least one record
};

// Moves the waiting frames into `a` and `b` (the same records after each one's entries; either
// may be null). Frames that do not fit in the smaller section wait for the next tick. The buffers'
// set_size() must have been called (the entries are written).
VoiceTotals append_voice_records(std::span<User* const> users, SnapshotBuffer* a, SnapshotBuffer* b);

// Drops every waiting frame (no member listens); returns how many.
size_t discard_voice(std::span<User* const> users);

}  // namespace embody::server
