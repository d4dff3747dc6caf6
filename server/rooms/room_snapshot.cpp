#include "rooms/room_snapshot.hpp"

#include <chrono>

namespace embody::server {

namespace {

protocol::Vec3 to_wire(const vec3& v) { return {v.x, v.y, v.z}; }
protocol::Quat to_wire(const quat& q) { return {q.x, q.y, q.z, q.w}; }

// Brings the user's room-strand state up to date with what its session published.
void take_input(User& u) {
  if (u.pose.take(u.last_input)) u.has_input = true;
  const Avatar* avatar = u.avatar.load(std::memory_order_acquire);
  if (avatar != u.solved_avatar) {
    u.ik.reset();
    u.solved_avatar = avatar;
  }
  if (float h = u.requested_height.exchange(0.0f, std::memory_order_acq_rel); h > 0.0f) {
    u.calibration.height = h;
    float span = u.requested_arm_span.exchange(0.0f, std::memory_order_acq_rel);
    u.calibration.arm_span = span > 0.0f ? span : 0.0f;
    u.told_height = true;
    u.told_arm_span = span > 0.0f;
    u.ik.reset();
  }
}

// What the client did not say, measured from its tracking: the height once (after the first
// seconds of head tracking; the solve then starts afresh at the new scale), the arm span whenever
// a wider T is seen (the arms refit, the pose does not jump).
void measure_calibration(User& u, float dt) {
  if ((u.told_height && u.told_arm_span) || !u.has_input) return;
  u.measured.observe(u.last_input.frame, dt);
  if (!u.told_height && !u.measured_height_taken) {
    if (const float h = u.measured.height(); h > 0.0f) {
      u.calibration.height = h;
      u.measured_height_taken = true;
      u.measured_height.store(h, std::memory_order_relaxed);
    }
  }
  if (!u.told_arm_span)
    if (const float span = u.measured.arm_span(u.calibration.height); span > u.calibration.arm_span) {
      u.calibration.arm_span = span;
      u.measured_arm_span.store(span, std::memory_order_relaxed);
    }
}

// An entry carries at most one rotation per body slot: the wire limit is the slot table's size.
static_assert(protocol::kMaxSnapshotBones == kBodySlotCount,
              "protocol/snapshot_frame.hpp's kMaxSnapshotBones must equal common's body slot count");

void fill_entry(const User& u, protocol::SnapshotEntry& e) {
  const Avatar& avatar = *u.solved_avatar;
  e.id = u.id;
  e.ack_seq = u.last_input.seq;
  e.flags = u.has_input ? u.last_input.tracked_flags : 0;
  e.root_position = to_wire(u.output.root_position);
  e.root_rotation = to_wire(u.output.root_rotation);
  e.scale = u.output.scale;
  e.hips_translation = to_wire(u.output.hips_translation);
  // The avatar's present body slots, in canonical order (the catalog's bone_order).
  uint8_t n = 0;
  for (size_t i = 0; i < kBodySlotCount; ++i)
    if (avatar.humanoid.nodes[i] >= 0) e.bones[n++] = to_wire(u.output.local_rotation[i]);
  e.bone_count = n;
  const auto& f = u.last_input.frame;
  e.buttons = {f.left_grip, f.left_trigger, f.right_grip, f.right_trigger};
  // The extension (written only into the extended snapshot): the solve's arm stretch, and the
  // fingers, relayed where the client tracked them and derived from the buttons elsewhere.
  e.arm_stretch = u.output.arm_stretch;
  e.hands = protocol::snapshot_hands(u.has_input ? u.last_input.hands : protocol::HandsBlock{}, e.buttons);
}

// The same entry into both snapshots: extended (flag bit 3 set) and plain (clear).
void add_entry(protocol::SnapshotEntry& e, const SnapshotWriters& writers) {
  if (writers.extended) {
    e.flags |= protocol::entry_extended;
    (void)writers.extended->add(e);
    e.flags &= static_cast<uint8_t>(~protocol::entry_extended);
  }
  if (writers.plain) (void)writers.plain->add(e);
}

std::span<const uint8_t> finished(protocol::SnapshotWriter* writer) {
  if (!writer) return {};
  auto bytes = writer->finish();
  return bytes ? *bytes : std::span<const uint8_t>();
}

}  // namespace

SnapshotBytes build_room_snapshots(std::span<User* const> users, uint32_t tick, float dt, SnapshotWriters writers,
                                   protocol::SnapshotEntry& entry, TickTotals& totals) {
  using Clock = std::chrono::steady_clock;
  if (writers.plain) (void)writers.plain->begin(tick, users.size());
  if (writers.extended) (void)writers.extended->begin(tick, users.size());
  const auto started = Clock::now();
  for (User* u : users) {
    take_input(*u);
    measure_calibration(*u, dt);
    solve(*u->solved_avatar->rig, u->calibration, u->last_input.frame, u->ik, dt, u->output);
    fill_entry(*u, entry);
    add_entry(entry, writers);
  }
  totals.ik_ns += static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - started).count());
  totals.solved += users.size();
  return {finished(writers.plain), finished(writers.extended)};
}

std::span<const uint8_t> build_room_snapshot(std::span<User* const> users, uint32_t tick, float dt,
                                             protocol::SnapshotWriter& writer, protocol::SnapshotEntry& entry,
                                             TickTotals& totals) {
  return build_room_snapshots(users, tick, dt, {&writer, nullptr}, entry, totals).plain;
}

}  // namespace embody::server
