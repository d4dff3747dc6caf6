// The hands block of the "hands" extension (PROTOCOL.md 4.4): 32 bytes of finger curls, the same
// in a pose frame (after its 96 bytes, pose flag bit 3) and in an extended snapshot entry (after
// its arm stretch). Per hand, five fingers (thumb, index, middle, ring, little), 3 bytes each.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include <embody/protocol/protocol_error.hpp>
#include <embody/protocol/wire_types.hpp>

namespace embody::protocol {

inline constexpr size_t kHandsBlockSize = 32;
inline constexpr uint8_t kHandsVersion = 1;
inline constexpr size_t kFingerCount = 5;

enum class Finger : uint8_t { thumb, index, middle, ring, little };

enum HandFlags : uint8_t {
  hand_left_tracked = 1u << 0,   // the left hand's fingers come from hand tracking
  hand_right_tracked = 1u << 1,  // ... the right's
  hand_flags_known = 0x03,       // bits 2-7 reserved, zero
};

struct FingerCurl {
  uint8_t base = 0;    // 0 straight .. 255 fully curled: the knuckle (the thumb's base joint)
  uint8_t tip = 0;     // 0 .. 255: the two outer joints together
  int8_t spread = 0;   // -127..127, sideways at the knuckle, + away from the middle finger
                       // (for the middle finger: + toward the thumb); -128 decodes as -127
  friend bool operator==(const FingerCurl&, const FingerCurl&) = default;
};

using HandCurls = std::array<FingerCurl, kFingerCount>;  // indexed by Finger

struct HandsBlock {
  uint8_t flags = 0;               // HandFlags
  uint8_t version = kHandsVersion;
  HandCurls left{}, right{};
  friend bool operator==(const HandsBlock&, const HandsBlock&) = default;
};

// Byte offsets inside the block.
namespace hands_offset {
inline constexpr size_t flags = 0, version = 1, left = 2, right = 17;
inline constexpr size_t finger_stride = 3;
}  // namespace hands_offset

// Writes kHandsBlockSize bytes at `p`, values as given (no validation).
void put_hands(uint8_t* p, const HandsBlock& hands);
// Reads kHandsBlockSize bytes at `p`, as they are (no validation; a spread of -128 reads -127).
HandsBlock get_hands(const uint8_t* p);
// The pose decoder's checks of a block a client sent: pose_invalid when the version is not 1
// ("pose.hands.version: 2, expected 1") or a reserved flag bit is set ("pose.hands.flags: ...").
std::optional<Error> check_hands(const HandsBlock& hands);

// The curls a hand without hand tracking gets from its controller's buttons (PROTOCOL.md 4.4):
// index = trigger, middle/ring/little = grip, thumb = max(grip, trigger) / 2, spread 0.
HandCurls curls_from_buttons(uint8_t grip, uint8_t trigger);
// The block a snapshot entry carries for a user whose last pose frame sent `sent` (flags 0 when
// it had no hands block): each hand whose tracked bit is set is relayed, the other is derived
// from its buttons and its bit is clear. Version is always 1.
HandsBlock snapshot_hands(const HandsBlock& sent, const Buttons& buttons);

}  // namespace embody::protocol
