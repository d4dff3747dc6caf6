// The client protocol's phases (protocol/PROTOCOL.md section 2) as one explicit machine: the only
// place that decides which transition is allowed and which message a phase accepts. Pure: the
// session applies events and asks questions; tests walk every transition and every refusal.
//
//   connected --hello_accepted--> hello --room_resolved--> joining --joined--> in_room
//       ^                           |  \                      |                 |
//       +------join_refused---------+   (refused: back to connected after a hello,
//                                        to roomless after a join)          join_requested
//   roomless --join_requested--> hello                                          |
//   any open phase --close_decided--> closing;  any phase --transport_closed--> closed
#pragma once

#include <optional>
#include <string_view>

#include <embody/protocol/protocol_error.hpp>

namespace embody::server {

enum class Phase {
  connected,  // upgraded; no accepted hello (a refused hello leaves the session here)
  hello,      // hello accepted: identified; its room (or a join's) is being looked up
  joining,    // the room was asked to add the user; its answer is on the way
  in_room,    // welcome sent: a member of exactly one room
  roomless,   // identified, in no room (a join was refused): join may be sent again
  closing,    // a close was decided: nothing more goes out but the close frame
  closed,     // the transport is gone
};

enum class PhaseEvent { hello_accepted, room_resolved, joined, join_refused, join_requested, close_decided, transport_closed };

// What a client sent, as far as the phase machine cares.
enum class MessageKind { hello, join, set_avatar, calibrate, ping, bye, pose };

std::string_view phase_name(Phase phase);

class SessionPhase {
 public:
  Phase phase() const { return phase_; }
  // Applies `event`; false (phase unchanged) when the phase does not allow it.
  bool apply(PhaseEvent event);
  // Identified: hello was accepted and the session is not closing.
  bool identified() const;
  bool open() const { return phase_ != Phase::closing && phase_ != Phase::closed; }
  // Whether the current phase accepts a message of `kind`; the refusal otherwise. Messages that
  // arrive after a close was decided are not refused: they are ignored (nullopt, check open()).
  std::optional<protocol::Error> refusal(MessageKind kind) const;

 private:
  Phase phase_ = Phase::connected;
  bool via_join_ = false;  // the lookup under way came from a join (a refusal leaves it roomless)
};

}  // namespace embody::server
