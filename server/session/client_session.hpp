// One client's protocol session (protocol/PROTOCOL.md section 2): hello, rooms, avatar, poses,
// errors and the close, on top of whatever transport carries its messages (net/WsConnection).
//
// Ownership rules:
// - Everything here runs on one strand, the connection's, except the RoomMember calls and
//   shut_down, which only post to it (offer_snapshot swaps a lock-free slot and posts a wake-up).
// - The phase (session_phase.hpp) decides every transition; a message the phase does not accept
//   is refused there, and input the policy (input_policy.hpp) does not admit is dropped there.
// - The session reaches a room only by posting (Room::request_join, leave, announce_avatar). For
//   every request_join it posts exactly one leave to the same room, later, when it moves on or
//   closes (whatever the room answered), so a room never keeps a member whose session is gone.
// - It holds its transport weakly: a session that outlives its connection (a room's post in
//   flight) sends nothing more.
// - One User record per room visit (rooms/user.hpp): a join makes a fresh one.
// - Avatar fetches from the cluster's store (an id this node lacks) start only for a hello whose
//   token verified, or a set_avatar after it, one at a time and kMaxAvatarFetches per session;
//   past them an unknown id is unknown_avatar.
// - A join that would create a room takes a token of the peer's address group
//   (SessionContext::room_creations, max-rooms-per-minute); joining a room that exists takes none.
#pragma once

#include <boost/asio/any_io_executor.hpp>
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include <embody/ik/solver.hpp>
#include <embody/protocol/messages.hpp>
#include "rooms/room_member.hpp"
#include "rooms/snapshot_parts.hpp"
#include "rooms/snapshot_pool.hpp"
#include "session/address_group.hpp"
#include "session/input_policy.hpp"
#include "session/jwt.hpp"
#include "session/session_context.hpp"
#include "session/session_phase.hpp"
#include "session/session_transport.hpp"

namespace embody::server {

struct Avatar;
struct Claim;
struct User;

class ClientSession final : public RoomMember, public std::enable_shared_from_this<ClientSession> {
 public:
  using Clock = std::chrono::steady_clock;

  static constexpr int kMaxAvatarFetches = 4;  // a session's fetches of unknown avatar ids, in all

  // `peer`: the address group the connection came from (room creation is counted by it).
  ClientSession(boost::asio::any_io_executor strand, SessionContext context, AddressGroup peer = {});
  ~ClientSession() override;

  // --- From the transport, on the strand.
  void attach(std::weak_ptr<SessionTransport> transport);
  // over_address_cap: the upgrade passed max-connections-per-ip; the session refuses it
  // (too_many_connections) and closes.
  void on_open(bool over_address_cap = false);
  void on_text(std::string_view text);
  void on_binary(std::span<const uint8_t> frame);
  void on_oversized(size_t bytes);
  // Every 250 ms: the hello deadline and the token's expiry.
  void on_timer(Clock::time_point now);
  void on_transport_closed();
  // The newest snapshot to write, if one is waiting (the transport's write path); none from a
  // room the session is no longer in.
  SnapshotRef take_snapshot();
  // What of `snapshot` this session is sent: with "voice", the others' voice records too.
  SnapshotParts parts_of(const SnapshotRef& snapshot) const;
  uint32_t user_id() const { return user_id_; }

  // --- Any thread.
  // A server_shutdown error, then close 1001.
  void shut_down();

  // --- RoomMember (any thread; each only posts to the strand).
  bool alive() const override { return alive_.load(std::memory_order_acquire); }
  void post_text(uint64_t from_room, std::shared_ptr<const std::string> text) override;
  void offer_snapshot(SnapshotRef snapshot) override;
  void post_joined(std::shared_ptr<Room> room, uint64_t ticket, std::string welcome) override;
  void post_join_refused(uint64_t ticket, protocol::Error error) override;
  void post_redirect(uint64_t from_room, std::string url) override;

 private:
  // after_fetch: the avatar was asked of the cluster's store already (do not ask again).
  void handle_hello(const protocol::Hello& hello, bool after_fetch = false);
  void handle_join(const std::string& room);
  void handle_set_avatar(const std::string& avatar_id, bool after_fetch = false);
  // In a cluster: an avatar id this node does not list may be an upload of another node. Asks
  // the store (off this strand), then runs `then` here unless the session moved on meanwhile.
  // can_fetch: there is a store, and this session has a fetch left and none under way.
  bool can_fetch(const std::string& avatar_id) const;
  void fetch_then(const std::string& avatar_id, std::function<void(ClientSession&)> then);
  bool wear(const Avatar* avatar);
  void handle_calibrate(double height, std::optional<double> arm_span);
  void handle_pose(std::span<const uint8_t> frame);
  void handle_voice(std::span<const uint8_t> frame);
  bool admit(InputKind kind);

  void resolve_room(const std::string& room_name);
  void on_claim(const std::string& room_name, uint64_t generation, const Claim& claim);
  void join_local(const std::string& room_name);
  void refuse_resolution(const protocol::Error& error, const std::string& room_name);
  // Keeps what the room measured of this user's height and arm span for the next room.
  void keep_measured_calibration(const User& user);
  void leave_room();
  void redirect(const std::string& url);

  void send(std::shared_ptr<const std::string> text);
  void refuse(const protocol::Error& error);
  void close_with(uint16_t code, std::string reason);
  double now_seconds() const;

  boost::asio::any_io_executor strand_;
  SessionContext ctx_;
  const AddressGroup peer_;
  std::weak_ptr<SessionTransport> transport_;
  SessionPhase phase_;
  InputPolicy policy_;
  std::atomic<bool> alive_{true};
  Clock::time_point opened_at_;

  // Identity (from hello) and what the client asked for since; copied into each room visit.
  uint32_t user_id_ = 0;
  std::string name_;
  const Avatar* avatar_ = nullptr;
  Calibration calibration_;
  bool told_height_ = false, told_arm_span_ = false;  // the client said them (hello.height, calibrate)
  float measured_height_ = 0.0f, measured_arm_span_ = 0.0f;  // what its last room measured (0: nothing)
  bool wants_hands_ = false;              // hello.features had "hands": kept across joins
  bool wants_voice_ = false;              // ... "voice"
  bool may_speak_ = true;                 // false: the token said "speak": false
  double voice_forbidden_told_at_ = -1e9; // voice_forbidden is sent at most once a second
  // The user id when the session has "voice", else 0: read by offer_snapshot on a room's strand.
  std::atomic<uint32_t> voice_listener_{0};
  std::optional<TokenClaims> claims_;     // with --auth-secret: what the hello's token granted

  // The room visit: the room asked (and, once in_room, joined), and this visit's user record.
  std::shared_ptr<Room> room_;
  std::shared_ptr<User> user_;
  uint64_t join_ticket_ = 0;             // the request_join whose answer is awaited
  uint64_t lookup_generation_ = 0;       // the cluster look-up whose answer is awaited
  uint64_t fetch_generation_ = 0;        // the avatar fetch whose answer is awaited
  int fetches_started_ = 0;              // of kMaxAvatarFetches
  bool fetch_under_way_ = false;         // one at a time

  // Snapshot hand-off from the room's tick (any thread) to the transport (this strand).
  SnapshotSlot snapshot_;
  std::atomic<bool> wake_posted_{false};
};

}  // namespace embody::server
