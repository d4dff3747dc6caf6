// The chaos mode's schedule: which kind each actor is and every random choice an actor makes
// (what to do next, for how long), all drawn from a seeded generator of its own so that one
// --seed gives one schedule. Pure: no I/O, no clock; the actors ask, this answers.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace embody::sim::chaos {

enum class ActorKind : uint8_t {
  well_behaved,    // hello, poses at 72 Hz, reads and decodes everything; must never be refused
  room_changer,    // as well_behaved, and moves between rooms with join
  avatar_flooder,  // set_avatar far above its bucket
  ping_flooder,    // ping far above its bucket
  pose_flooder,    // pose frames far above --max-pose-rate
  staller,         // stops reading, later closes (several ways) or waits to be closed
  abrupt,          // closes mid-handshake, right after hello, mid-frame
  malformed,       // malformed text and binary frames now and then
};
inline constexpr size_t kActorKinds = 8;

std::string_view kind_name(ActorKind k);
std::optional<ActorKind> kind_from_name(std::string_view name);

// splitmix64: small, fast, and the same numbers on every platform (std's distributions are not).
class ChaosRng {
 public:
  explicit ChaosRng(uint64_t seed) : state_(seed) {}
  // The generator of actor `actor` under run seed `seed` (independent streams per actor).
  static ChaosRng for_actor(uint64_t seed, size_t actor);
  uint64_t next();
  uint64_t below(uint64_t n);           // uniform in [0, n); n > 0
  double uniform(double lo, double hi); // uniform in [lo, hi)
  bool chance(double p);                // true with probability p
  // An index drawn with the given weights (not all zero).
  size_t weighted(const double* weights, size_t count);

 private:
  uint64_t state_;
};

// The kinds of `users` actors: the default mix (a pattern of 12 repeated, well-behaved users
// first so that even a small run has observers), or when `only` is given, its kinds in turn.
std::vector<ActorKind> assign_kinds(size_t users, const std::vector<ActorKind>& only);

// How an actor that is done leaves.
enum class CloseStyle : uint8_t {
  close_frame,  // a WebSocket close (1000) and wait for the reply
  fin,          // TCP close without a close frame
  rst,          // SO_LINGER 0: a reset
  bye,          // the protocol's bye; the server closes with 1000
};
inline constexpr size_t kCloseStyles = 4;
std::string_view close_style_name(CloseStyle s);

// One abrupt episode.
enum class AbruptStyle : uint8_t {
  tcp_connect_close,     // TCP connect, then close
  half_http_upgrade,     // half of the GET /ws upgrade request, then close
  upgrade_then_close,    // the upgrade done, no hello, closed (close frame or not)
  hello_then_close,      // hello and at once a close (TCP FIN, RST or close frame), no wait
  hello_bye_close,       // hello, bye, TCP close without waiting
  welcome_then_close,    // welcomed, then closed without bye (FIN, RST or close frame)
  welcome_half_frame,    // welcomed, then half a WebSocket frame and a TCP close
  hello_half_frame,      // hello, then half a frame (no wait for welcome) and a close
};
inline constexpr size_t kAbruptStyles = 8;
std::string_view abrupt_style_name(AbruptStyle s);

// One malformed message (sent by a welcomed malformed actor).
enum class MalformedKind : uint8_t {
  bad_json,             // bad_json
  not_an_object,        // not_an_object
  unknown_type,         // unknown_type
  missing_field,        // missing_field (ping without t)
  bad_field,            // bad_field (calibrate.height 9)
  bad_utf8,             // a text frame that is not UTF-8 (Beast's own check or bad_json)
  deep_json,            // json_too_deep
  pose_reserved_flags,  // pose_invalid
  pose_not_unit,        // pose_invalid
  pose_short,           // bad_frame_size, fatal 1002
  binary_kind_2,        // bad_frame_kind, fatal 1003
  json_too_large,       // json_too_large or frame_too_large, fatal 1009
  unmasked_frame,       // a WebSocket protocol violation (the transport closes)
  pose_hands_version,   // a 128-byte frame whose hands block says version 2: pose_invalid
  pose_hands_reserved,  // ... whose hands block sets reserved hand_flags bits: pose_invalid
  pose_hands_short,     // 127 bytes with the hands flag: bad_frame_size, fatal 1002
  voice_too_large,      // a 600-byte voice frame: voice_invalid
  voice_flags,          // a voice frame with a reserved flag bit: voice_invalid
};
inline constexpr size_t kMalformedKinds = 18;
std::string_view malformed_name(MalformedKind k);
bool malformed_is_fatal(MalformedKind k);  // the server is expected to close after it

// The next choice of each kind, drawn from the actor's generator.
CloseStyle pick_close(ChaosRng& rng);
AbruptStyle pick_abrupt(ChaosRng& rng);
MalformedKind pick_malformed(ChaosRng& rng);  // non-fatal ones most of the time

// Rooms: `shared` rooms everyone uses (chaos-0 ..) and a few short-lived ones (chaos-t0 ..)
// that actors create and leave, so rooms and their claims come and go.
inline constexpr size_t kTransientRooms = 4;
std::string room_name(size_t index, size_t shared);  // index < shared + kTransientRooms
size_t pick_room(ChaosRng& rng, size_t shared, bool transient_too);
size_t pick_other_room(ChaosRng& rng, size_t current, size_t shared);

}  // namespace embody::sim::chaos
