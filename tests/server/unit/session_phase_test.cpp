#include "session/session_phase.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace embody::server {
namespace {

using protocol::protocol_error;

const std::vector<PhaseEvent> kEvents = {PhaseEvent::hello_accepted, PhaseEvent::room_resolved, PhaseEvent::joined,
                                         PhaseEvent::join_refused,   PhaseEvent::join_requested, PhaseEvent::close_decided,
                                         PhaseEvent::transport_closed};
const std::vector<MessageKind> kKinds = {MessageKind::hello, MessageKind::join, MessageKind::set_avatar, MessageKind::calibrate,
                                         MessageKind::ping,  MessageKind::bye,  MessageKind::pose};

// A machine driven into `target` by the events a real session would apply.
SessionPhase in_phase(Phase target, bool via_join = false) {
  SessionPhase p;
  auto go = [&](PhaseEvent e) { EXPECT_TRUE(p.apply(e)); };
  if (target == Phase::connected) return p;
  if (target == Phase::closed) {
    go(PhaseEvent::transport_closed);
    return p;
  }
  if (target == Phase::closing) {
    go(PhaseEvent::close_decided);
    return p;
  }
  go(PhaseEvent::hello_accepted);
  if (via_join || target == Phase::roomless) {
    go(PhaseEvent::room_resolved);
    go(PhaseEvent::joined);
    go(PhaseEvent::join_requested);
    if (target == Phase::roomless) {
      go(PhaseEvent::join_refused);
      return p;
    }
  }
  if (target == Phase::hello) return p;
  go(PhaseEvent::room_resolved);
  if (target == Phase::joining) return p;
  go(PhaseEvent::joined);
  return p;
}

// The whole transition table: from every phase, every event either moves to the one phase the
// protocol says or is refused and changes nothing.
TEST(SessionPhase, EveryTransitionAndEveryRefusal) {
  struct Row {
    Phase from;
    PhaseEvent event;
    std::optional<Phase> to;  // nullopt: refused
  };
  const std::vector<Phase> all = {Phase::connected, Phase::hello,   Phase::joining, Phase::in_room,
                                  Phase::roomless,  Phase::closing, Phase::closed};
  auto expected = [](Phase from, PhaseEvent e) -> std::optional<Phase> {
    const bool open = from != Phase::closing && from != Phase::closed;
    switch (e) {
      case PhaseEvent::hello_accepted: return from == Phase::connected ? std::optional(Phase::hello) : std::nullopt;
      case PhaseEvent::room_resolved: return from == Phase::hello ? std::optional(Phase::joining) : std::nullopt;
      case PhaseEvent::joined: return from == Phase::joining ? std::optional(Phase::in_room) : std::nullopt;
      case PhaseEvent::join_refused:
        // Reached by a hello (not via join): back to connected.
        return from == Phase::hello || from == Phase::joining ? std::optional(Phase::connected) : std::nullopt;
      case PhaseEvent::join_requested:
        return from == Phase::in_room || from == Phase::roomless ? std::optional(Phase::hello) : std::nullopt;
      case PhaseEvent::close_decided: return open ? std::optional(Phase::closing) : std::nullopt;
      case PhaseEvent::transport_closed: return from != Phase::closed ? std::optional(Phase::closed) : std::nullopt;
    }
    return std::nullopt;
  };
  int checked = 0;
  for (Phase from : all)
    for (PhaseEvent e : kEvents) {
      SessionPhase p = in_phase(from);
      ASSERT_EQ(p.phase(), from);
      const auto want = expected(from, e);
      EXPECT_EQ(p.apply(e), want.has_value()) << phase_name(from) << " event " << static_cast<int>(e);
      EXPECT_EQ(p.phase(), want.value_or(from)) << phase_name(from) << " event " << static_cast<int>(e);
      ++checked;
    }
  EXPECT_EQ(checked, 49);
}

// A refused join leaves the session in no room if it came from a join, and without identity
// (a corrected hello is allowed) if it came from the hello.
TEST(SessionPhase, RefusedJoinGoesBackToWhereItCameFrom) {
  SessionPhase from_hello = in_phase(Phase::joining);
  EXPECT_TRUE(from_hello.apply(PhaseEvent::join_refused));
  EXPECT_EQ(from_hello.phase(), Phase::connected);
  EXPECT_FALSE(from_hello.refusal(MessageKind::hello)) << "a corrected hello must be accepted";

  SessionPhase from_join = in_phase(Phase::joining, /*via_join=*/true);
  EXPECT_TRUE(from_join.apply(PhaseEvent::join_refused));
  EXPECT_EQ(from_join.phase(), Phase::roomless);
  EXPECT_FALSE(from_join.refusal(MessageKind::join));
  EXPECT_EQ(from_join.refusal(MessageKind::hello)->code, protocol_error::already_joined);
  // A hello after that join resets the origin: its own refusal goes back to connected.
  SessionPhase again = in_phase(Phase::roomless);
  EXPECT_TRUE(again.apply(PhaseEvent::join_requested));
  EXPECT_TRUE(again.apply(PhaseEvent::join_refused));
  EXPECT_EQ(again.phase(), Phase::roomless);
}

// Which messages each phase takes, and the code of every refusal.
TEST(SessionPhase, MessagesEachPhaseAccepts) {
  using E = protocol_error;
  struct Expect {
    Phase phase;
    std::vector<std::optional<E>> by_kind;  // in kKinds order: hello, join, set_avatar, calibrate, ping, bye, pose
  };
  const std::optional<E> ok;
  const std::vector<Expect> table = {
      {Phase::connected, {ok, E::hello_required, E::hello_required, E::hello_required, ok, ok, E::hello_required}},
      {Phase::hello, {E::already_joined, E::already_joined, ok, ok, ok, ok, ok}},
      {Phase::joining, {E::already_joined, E::already_joined, ok, ok, ok, ok, ok}},
      {Phase::in_room, {E::already_joined, ok, ok, ok, ok, ok, ok}},
      {Phase::roomless, {E::already_joined, ok, ok, ok, ok, ok, ok}},
      // After a close is decided nothing is refused: it is ignored (the session checks open()).
      {Phase::closing, {ok, ok, ok, ok, ok, ok, ok}},
      {Phase::closed, {ok, ok, ok, ok, ok, ok, ok}},
  };
  for (const auto& row : table) {
    const SessionPhase p = in_phase(row.phase);
    for (size_t k = 0; k < kKinds.size(); ++k) {
      const auto refusal = p.refusal(kKinds[k]);
      ASSERT_EQ(refusal.has_value(), row.by_kind[k].has_value()) << phase_name(row.phase) << " kind " << k;
      if (refusal) {
        EXPECT_EQ(refusal->code, *row.by_kind[k]) << phase_name(row.phase) << " kind " << k;
        EXPECT_FALSE(refusal->message.empty());
      }
    }
    EXPECT_EQ(p.identified(), row.phase == Phase::hello || row.phase == Phase::joining || row.phase == Phase::in_room ||
                                  row.phase == Phase::roomless);
  }
}

}  // namespace
}  // namespace embody::server
