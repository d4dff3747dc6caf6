#include <embody/protocol/hands_block.hpp>

#include <algorithm>
#include <string>

#include <embody/protocol/byte_io.hpp>

namespace embody::protocol {
namespace {

void put_hand(uint8_t* p, const HandCurls& hand) {
  for (const FingerCurl& f : hand) {
    le::put_u8(p + 0, f.base);
    le::put_u8(p + 1, f.tip);
    le::put_u8(p + 2, static_cast<uint8_t>(f.spread));
    p += hands_offset::finger_stride;
  }
}

HandCurls get_hand(const uint8_t* p) {
  HandCurls hand;
  for (FingerCurl& f : hand) {
    f.base = le::get_u8(p + 0);
    f.tip = le::get_u8(p + 1);
    // -128 has no mirror image: read it as -127 so that spreads stay symmetric.
    f.spread = static_cast<int8_t>(std::max<int>(-127, static_cast<int8_t>(le::get_u8(p + 2))));
    p += hands_offset::finger_stride;
  }
  return hand;
}

}  // namespace

void put_hands(uint8_t* p, const HandsBlock& hands) {
  le::put_u8(p + hands_offset::flags, hands.flags);
  le::put_u8(p + hands_offset::version, hands.version);
  put_hand(p + hands_offset::left, hands.left);
  put_hand(p + hands_offset::right, hands.right);
}

HandsBlock get_hands(const uint8_t* p) {
  HandsBlock out;
  out.flags = le::get_u8(p + hands_offset::flags);
  out.version = le::get_u8(p + hands_offset::version);
  out.left = get_hand(p + hands_offset::left);
  out.right = get_hand(p + hands_offset::right);
  return out;
}

std::optional<Error> check_hands(const HandsBlock& hands) {
  if (hands.version != kHandsVersion)
    return make_error(protocol_error::pose_invalid,
                      "pose.hands.version: " + std::to_string(hands.version) + ", expected 1");
  if (hands.flags & ~hand_flags_known)
    return make_error(protocol_error::pose_invalid, "pose.hands.flags: reserved bits set");
  return std::nullopt;
}

HandCurls curls_from_buttons(uint8_t grip, uint8_t trigger) {
  const auto curl = [](uint8_t v) { return FingerCurl{v, v, 0}; };
  HandCurls hand;
  hand[size_t(Finger::thumb)] = curl(static_cast<uint8_t>(std::max(grip, trigger) / 2));
  hand[size_t(Finger::index)] = curl(trigger);
  hand[size_t(Finger::middle)] = curl(grip);
  hand[size_t(Finger::ring)] = curl(grip);
  hand[size_t(Finger::little)] = curl(grip);
  return hand;
}

HandsBlock snapshot_hands(const HandsBlock& sent, const Buttons& buttons) {
  HandsBlock out;
  out.version = kHandsVersion;
  out.flags = sent.flags & hand_flags_known;
  out.left = (out.flags & hand_left_tracked) ? sent.left
                                             : curls_from_buttons(buttons.left_grip, buttons.left_trigger);
  out.right = (out.flags & hand_right_tracked)
                  ? sent.right
                  : curls_from_buttons(buttons.right_grip, buttons.right_trigger);
  return out;
}

}  // namespace embody::protocol
