// Snapshot frame, server to client (kind 2, little-endian): an 8-byte header, then one entry per
// avatar in the room of 44 + 4 * bone_count bytes. Layout in PROTOCOL.md "Snapshot frame" (4.2).
// An entry with flag bit 3 (the "hands" extension, PROTOCOL.md 4.4) has 36 more bytes after its
// buttons: the arm stretch of both sides and a hands block.
//
// The server encodes one snapshot per room per tick on its hot path, so SnapshotWriter writes into
// a buffer the caller owns and sized once (snapshot_capacity): begin / add / finish never allocate.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <embody/protocol/hands_block.hpp>
#include <embody/protocol/protocol_error.hpp>
#include <embody/protocol/voice_frame.hpp>
#include <embody/protocol/wire_types.hpp>

namespace embody::protocol {

inline constexpr size_t kSnapshotHeaderSize = 8;
inline constexpr size_t kSnapshotEntryFixedSize = 44;  // every field of an entry but the bones
inline constexpr size_t kMaxSnapshotBones = 21;        // the body slots (common/avatar/humanoid.hpp)
inline constexpr size_t kMaxSnapshotAvatars = 65535;   // avatar_count is a u16
// An extended entry's extension: u16 arm_stretch_left, u16 arm_stretch_right, the hands block.
inline constexpr size_t kSnapshotExtensionSize = 4 + kHandsBlockSize;  // 36
inline constexpr float kArmStretchUnit = 32768.0f;  // arm_stretch on the wire: factor x 32768
// The header's byte 1: bit 7 says voice records follow the entries (the "voice" extension,
// PROTOCOL.md 4.5; set only for sessions that asked for it). Bits 0-6 are reserved, zero in v1.
inline constexpr uint8_t kSnapshotVoiceFlag = 0x80;

// Byte offsets of the header's and of an entry's fields (PROTOCOL.md 4.2). An entry's rotations
// start at `bones`; its four button bytes follow the last rotation.
namespace snapshot_header_offset {
inline constexpr size_t kind = 0, reserved = 1, avatar_count = 2, tick = 4;
}
namespace snapshot_entry_offset {
inline constexpr size_t id = 0, ack_seq = 4, bone_count = 6, flags = 7, root_position = 8,
                        root_rotation = 20, scale = 24, hips_translation = 28, bones = 40;
}
// Offsets inside the extension, which starts right after the entry's four button bytes.
namespace snapshot_extension_offset {
inline constexpr size_t arm_stretch_left = 0, arm_stretch_right = 2, hands = 4;
}

constexpr size_t snapshot_entry_size(size_t bone_count, bool extended = false) {
  return kSnapshotEntryFixedSize + 4 * bone_count + (extended ? kSnapshotExtensionSize : 0);
}
// Bytes a snapshot of `avatars` plain entries needs at most: size the writer's buffer with this.
constexpr size_t snapshot_capacity(size_t avatars, size_t bones = kMaxSnapshotBones) {
  return kSnapshotHeaderSize + avatars * snapshot_entry_size(bones);
}
// The same for a snapshot whose entries are extended (it fits plain ones too).
constexpr size_t extended_snapshot_capacity(size_t avatars, size_t bones = kMaxSnapshotBones) {
  return kSnapshotHeaderSize + avatars * snapshot_entry_size(bones, true);
}

enum SnapshotEntryFlags : uint8_t {
  entry_head_tracked = 1u << 0,   // the last solved pose frame had a valid head
  entry_left_tracked = 1u << 1,   // ... left controller
  entry_right_tracked = 1u << 2,  // ... right controller
  entry_extended = 1u << 3,       // the 36-byte extension follows the buttons ("hands")
  entry_flags_known = 0x0f,       // bits 4-7 reserved, zero in v1
};

// A factor on the wire: round(f x 32768) clamped to 0..65535 (a non-finite f as 1).
uint16_t encode_arm_stretch(float factor);
inline float decode_arm_stretch(uint16_t v) { return static_cast<float>(v) / kArmStretchUnit; }

struct SnapshotEntry {
  uint32_t id = 0;                            // the server-assigned user id (welcome.id, peer.id)
  uint16_t ack_seq = 0;                       // seq of the last pose frame solved for this user
  uint8_t flags = 0;                          // SnapshotEntryFlags
  Vec3 root_position;                         // avatar placement in the room, metres
  Quat root_rotation;                         // packed on the wire (smallest-three)
  float scale = 1.0f;                         // uniform avatar scale
  Vec3 hips_translation;                      // the hips node's local translation
  uint8_t bone_count = 0;                     // <= kMaxSnapshotBones
  std::array<Quat, kMaxSnapshotBones> bones;  // [0, bone_count): local rotations of the avatar's
                                              // present body slots in canonical order (packed)
  Buttons buttons;
  // The extension, written and read only when flags has entry_extended.
  std::array<float, 2> arm_stretch{1.0f, 1.0f};  // left, right: the arm's length factor
  HandsBlock hands;

  bool extended() const { return flags & entry_extended; }
};

struct Snapshot {
  uint32_t tick = 0;
  std::vector<SnapshotEntry> entries;
  std::vector<VoiceRecord> voice;  // the records after the entries (empty without the voice flag)
};

// `snapshot` (a whole frame without voice records) with the voice flag set and `records`
// appended: for tests and tools; the server gathers the same bytes without copying them.
std::vector<uint8_t> with_voice_records(std::span<const uint8_t> snapshot, std::span<const VoiceRecord> records);

class SnapshotWriter {
 public:
  SnapshotWriter() = default;
  explicit SnapshotWriter(std::span<uint8_t> buffer) : buffer_(buffer) {}

  // Points the writer at another buffer (and forgets any snapshot in progress).
  void reset(std::span<uint8_t> buffer);

  // Starts a snapshot of exactly `count` entries. Error (internal): count > 65535, or the buffer
  // cannot hold the header.
  Result<void> begin(uint32_t tick, size_t count);
  // Appends one entry; rotations are packed with pack_quat; the extension (arm_stretch, hands) is
  // written when entry.flags has entry_extended. Error (internal): not begun, more
  // entries than begin's count, bone_count > 21, or the buffer is full. Floats are written as
  // given: the caller hands in solved, finite values.
  Result<void> add(const SnapshotEntry& entry);
  // Ends the snapshot and returns the encoded bytes (a view into the caller's buffer, valid until
  // the next begin). Error (internal): fewer entries than begin's count, or not begun.
  Result<std::span<const uint8_t>> finish();

  size_t size() const { return used_; }

 private:
  std::span<uint8_t> buffer_;
  size_t used_ = 0;
  size_t expected_ = 0;
  size_t added_ = 0;
  bool open_ = false;
};

// Validates and decodes a whole snapshot. Errors: bad_frame_kind (first byte != 2, checked first),
// bad_frame_size (shorter or longer than its entries say, an extended entry's extension
// included; a voice record cut short), bad_field (a reserved header bit set, bone_count > 21, a
// voice record's length outside 1..504), each message naming the place
// ("snapshot.entries[3].bone_count: ...", "snapshot.voice[0]: truncated").
// The layout checks are walk_snapshot's (snapshot_scan.hpp): a frame decodes exactly when it
// scans, with the same error.
Result<Snapshot> decode_snapshot(std::span<const uint8_t> frame);
// The same, reusing `out`'s storage (no allocation once its vector has grown to the room size).
Result<void> decode_snapshot(std::span<const uint8_t> frame, Snapshot& out);

}  // namespace embody::protocol
