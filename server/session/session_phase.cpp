#include "session/session_phase.hpp"

namespace embody::server {

using protocol::protocol_error;

std::string_view phase_name(Phase phase) {
  switch (phase) {
    case Phase::connected: return "connected";
    case Phase::hello: return "hello";
    case Phase::joining: return "joining";
    case Phase::in_room: return "in_room";
    case Phase::roomless: return "roomless";
    case Phase::closing: return "closing";
    case Phase::closed: return "closed";
  }
  return "?";
}

bool SessionPhase::apply(PhaseEvent event) {
  const Phase from = phase_;
  switch (event) {
    case PhaseEvent::hello_accepted:
      if (from != Phase::connected) return false;
      via_join_ = false;
      phase_ = Phase::hello;
      return true;
    case PhaseEvent::room_resolved:
      if (from != Phase::hello) return false;
      phase_ = Phase::joining;
      return true;
    case PhaseEvent::joined:
      if (from != Phase::joining) return false;
      phase_ = Phase::in_room;
      return true;
    case PhaseEvent::join_refused:
      if (from != Phase::hello && from != Phase::joining) return false;
      phase_ = via_join_ ? Phase::roomless : Phase::connected;
      return true;
    case PhaseEvent::join_requested:
      if (from != Phase::in_room && from != Phase::roomless) return false;
      via_join_ = true;
      phase_ = Phase::hello;
      return true;
    case PhaseEvent::close_decided:
      if (!open()) return false;
      phase_ = Phase::closing;
      return true;
    case PhaseEvent::transport_closed:
      if (from == Phase::closed) return false;
      phase_ = Phase::closed;
      return true;
  }
  return false;
}

bool SessionPhase::identified() const {
  return phase_ == Phase::hello || phase_ == Phase::joining || phase_ == Phase::in_room || phase_ == Phase::roomless;
}

std::optional<protocol::Error> SessionPhase::refusal(MessageKind kind) const {
  using protocol::make_error;
  if (!open()) return std::nullopt;
  switch (kind) {
    case MessageKind::ping:
    case MessageKind::bye:
      return std::nullopt;
    case MessageKind::hello:
      if (phase_ == Phase::connected) return std::nullopt;
      return make_error(protocol_error::already_joined, "hello: already said");
    case MessageKind::join:
      if (phase_ == Phase::in_room || phase_ == Phase::roomless) return std::nullopt;
      if (phase_ == Phase::connected) return make_error(protocol_error::hello_required, "join: say hello first");
      return make_error(protocol_error::already_joined, "join: a join is still under way");
    case MessageKind::set_avatar:
    case MessageKind::calibrate:
    case MessageKind::pose:
      if (identified()) return std::nullopt;
      return make_error(protocol_error::hello_required,
                        kind == MessageKind::pose        ? "pose frame: say hello first"
                        : kind == MessageKind::calibrate ? "calibrate: say hello first"
                                                         : "set_avatar: say hello first");
  }
  return std::nullopt;
}

}  // namespace embody::server
