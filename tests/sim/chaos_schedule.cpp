#include "chaos_schedule.hpp"

#include <string>

namespace embody::sim::chaos {

namespace {

constexpr std::array<std::string_view, kActorKinds> kKindNames = {
    "well_behaved", "room_changer", "avatar_flooder", "ping_flooder",
    "pose_flooder", "staller",      "abrupt",         "malformed"};

// The default mix, per 12 actors: a quarter observers, the rest trouble of every sort.
constexpr std::array<ActorKind, 12> kPattern = {
    ActorKind::well_behaved, ActorKind::well_behaved,  ActorKind::room_changer, ActorKind::avatar_flooder,
    ActorKind::staller,      ActorKind::abrupt,        ActorKind::well_behaved, ActorKind::ping_flooder,
    ActorKind::pose_flooder, ActorKind::staller,       ActorKind::abrupt,       ActorKind::malformed};

}  // namespace

std::string_view kind_name(ActorKind k) { return kKindNames[static_cast<size_t>(k)]; }

std::optional<ActorKind> kind_from_name(std::string_view name) {
  for (size_t i = 0; i < kKindNames.size(); ++i)
    if (kKindNames[i] == name) return static_cast<ActorKind>(i);
  return std::nullopt;
}

ChaosRng ChaosRng::for_actor(uint64_t seed, size_t actor) {
  // Two rounds of mixing so that neighbouring seeds and actors give unrelated streams.
  ChaosRng mix(seed ^ (0x9e3779b97f4a7c15ull * (actor + 1)));
  mix.next();
  return ChaosRng(mix.next());
}

uint64_t ChaosRng::next() {
  uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

uint64_t ChaosRng::below(uint64_t n) { return n <= 1 ? 0 : next() % n; }

double ChaosRng::uniform(double lo, double hi) {
  const double unit = static_cast<double>(next() >> 11) * 0x1.0p-53;
  return lo + (hi - lo) * unit;
}

bool ChaosRng::chance(double p) { return uniform(0, 1) < p; }

size_t ChaosRng::weighted(const double* weights, size_t count) {
  double total = 0;
  for (size_t i = 0; i < count; ++i) total += weights[i];
  double at = uniform(0, total);
  for (size_t i = 0; i < count; ++i) {
    if (at < weights[i]) return i;
    at -= weights[i];
  }
  return count - 1;  // rounding at the very top
}

std::vector<ActorKind> assign_kinds(size_t users, const std::vector<ActorKind>& only) {
  std::vector<ActorKind> out(users);
  for (size_t i = 0; i < users; ++i) out[i] = only.empty() ? kPattern[i % kPattern.size()] : only[i % only.size()];
  return out;
}

std::string_view close_style_name(CloseStyle s) {
  static constexpr std::array<std::string_view, kCloseStyles> names = {"close_frame", "fin", "rst", "bye"};
  return names[static_cast<size_t>(s)];
}

std::string_view abrupt_style_name(AbruptStyle s) {
  static constexpr std::array<std::string_view, kAbruptStyles> names = {
      "tcp_connect_close", "half_http_upgrade",  "upgrade_then_close", "hello_then_close",
      "hello_bye_close",   "welcome_then_close", "welcome_half_frame", "hello_half_frame"};
  return names[static_cast<size_t>(s)];
}

std::string_view malformed_name(MalformedKind k) {
  static constexpr std::array<std::string_view, kMalformedKinds> names = {
      "bad_json",  "not_an_object",       "unknown_type",  "missing_field", "bad_field",
      "bad_utf8",  "deep_json",           "pose_reserved_flags", "pose_not_unit", "pose_short",
      "binary_kind_2", "json_too_large", "unmasked_frame", "pose_hands_version", "pose_hands_reserved",
      "pose_hands_short", "voice_too_large", "voice_flags"};
  return names[static_cast<size_t>(k)];
}

bool malformed_is_fatal(MalformedKind k) {
  return k == MalformedKind::bad_utf8 || k == MalformedKind::pose_short || k == MalformedKind::binary_kind_2 ||
         k == MalformedKind::json_too_large || k == MalformedKind::unmasked_frame ||
         k == MalformedKind::pose_hands_short;
}

CloseStyle pick_close(ChaosRng& rng) { return static_cast<CloseStyle>(rng.below(kCloseStyles)); }

AbruptStyle pick_abrupt(ChaosRng& rng) {
  // The ones that race hello against the close find ghosts: drawn twice as often.
  static constexpr double weights[kAbruptStyles] = {1, 1, 1, 2, 2, 1, 1, 2};
  return static_cast<AbruptStyle>(rng.weighted(weights, kAbruptStyles));
}

MalformedKind pick_malformed(ChaosRng& rng) {
  // A fatal one ends the actor's session: one in five, so that most of the time the session
  // lives on and shows that the refusal left it usable.
  static constexpr double weights[kMalformedKinds] = {2, 2, 2, 2, 2, 0.5, 2, 2, 2, 0.5, 0.5, 0.5, 0.5,
                                                                   2, 2, 0.5, 2, 2};
  return static_cast<MalformedKind>(rng.weighted(weights, kMalformedKinds));
}

std::string room_name(size_t index, size_t shared) {
  return index < shared ? "chaos-" + std::to_string(index) : "chaos-t" + std::to_string(index - shared);
}

size_t pick_room(ChaosRng& rng, size_t shared, bool transient_too) {
  // Mostly the shared rooms (where the observers are); transient ones now and then.
  if (transient_too && rng.chance(0.3)) return shared + rng.below(kTransientRooms);
  return rng.below(shared);
}

size_t pick_other_room(ChaosRng& rng, size_t current, size_t shared) {
  const size_t all = shared + kTransientRooms;
  size_t next = pick_room(rng, shared, true);
  if (next == current) next = (current + 1 + rng.below(all - 1)) % all;  // a join to the same room is refused
  return next;
}

}  // namespace embody::sim::chaos
