#include "rooms/room.hpp"

#include <boost/asio/post.hpp>

#include "app/metrics.hpp"
#include <embody/protocol/message_json.hpp>
#include "rooms/room_manager.hpp"
#include "rooms/room_snapshot.hpp"
#include "rooms/voice_relay.hpp"

namespace embody::server {

namespace net = boost::asio;

namespace {

using Clock = std::chrono::steady_clock;

protocol::PeerInfo peer_info(const User& u) {
  const Avatar* a = u.avatar.load(std::memory_order_acquire);
  return {u.id, u.name, a ? a->id : std::string()};
}

}  // namespace

Room::Room(net::io_context& ioc, RoomManager& manager, Metrics& metrics, RoomSettings settings, std::string name)
    : strand_(net::make_strand(ioc)), timer_(strand_), manager_(manager), metrics_(metrics), settings_(settings),
      name_(std::move(name)) {
  period_ = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / settings_.tick_rate));
  members_.reserve(settings_.max_users);
  user_ptrs_.reserve(settings_.max_users);
}

void Room::start() {
  net::post(strand_, [self = shared_from_this()] {
    self->next_deadline_ = Clock::now() + self->period_;
    self->schedule();
  });
}

void Room::schedule() {
  timer_.expires_at(next_deadline_);
  timer_.async_wait([self = shared_from_this()](boost::system::error_code ec) { self->on_tick(ec); });
}

void Room::on_tick(boost::system::error_code ec) {
  if (ec || stopped_) return;
  const auto started = Clock::now();
  tick(std::chrono::duration<float>(period_).count());
  const auto finished = Clock::now();
  metrics_.tick_seconds.observe(std::chrono::duration<double>(finished - started).count());
  metrics_.ticks.fetch_add(1, std::memory_order_relaxed);
  // Absolute deadlines: a late tick does not push every later one back. A tick that finishes
  // past the next deadline is an overrun; the missed deadlines are skipped, not run in a burst.
  next_deadline_ += period_;
  if (finished > next_deadline_) {
    metrics_.tick_overruns.fetch_add(1, std::memory_order_relaxed);
    while (next_deadline_ < finished) next_deadline_ += period_;
  }
  if (members_.empty()) {
    stopped_ = true;  // the manager drops an empty room; a join before that starts it again
    return;
  }
  schedule();
}

SnapshotRef Room::start_snapshot(bool wanted, size_t capacity, protocol::SnapshotWriter& writer) {
  if (!wanted) return {};
  SnapshotRef snapshot = pool_.acquire(capacity);
  SnapshotBuffer& buffer = SnapshotPool::writable(snapshot);
  writer.reset(std::span<uint8_t>(buffer.data(), buffer.capacity()));
  return snapshot;
}

void Room::tick(float dt) {
  if (members_.empty()) return;
  ++tick_number_;
  // At most two encodings per tick, never one per member: the plain snapshot for the members
  // that did not accept "hands", the extended one for those that did; each only when wanted.
  // The voice sent since the last tick rides behind the entries of the snapshots whose
  // recipients have "voice" (room space for it: voice_section_capacity).
  const size_t n = members_.size();
  size_t voice_room = 0;
  if (voice_plain_members_ + voice_extended_members_ > 0)
    voice_room = voice_section_capacity(user_ptrs_);
  else if (const size_t unheard = discard_voice(user_ptrs_); unheard > 0)
    metrics_.voice_unheard.fetch_add(unheard, std::memory_order_relaxed);
  const size_t plain_voice = voice_plain_members_ ? voice_room : 0;
  const size_t extended_voice = voice_extended_members_ ? voice_room : 0;
  SnapshotRef plain = start_snapshot(hands_members_ < n, protocol::snapshot_capacity(n) + plain_voice, writer_);
  SnapshotRef extended =
      start_snapshot(hands_members_ > 0, protocol::extended_snapshot_capacity(n) + extended_voice, extended_writer_);
  TickTotals totals;
  const SnapshotWriters writers{plain ? &writer_ : nullptr, extended ? &extended_writer_ : nullptr};
  const SnapshotBytes bytes = build_room_snapshots(user_ptrs_, tick_number_, dt, writers, entry_, totals);
  if (plain) SnapshotPool::writable(plain).set_size(bytes.plain.size());
  if (extended) SnapshotPool::writable(extended).set_size(bytes.extended.size());
  if (voice_room > 0) {
    const VoiceTotals voice = append_voice_records(user_ptrs_, plain && plain_voice ? &SnapshotPool::writable(plain) : nullptr,
                                                   extended && extended_voice ? &SnapshotPool::writable(extended) : nullptr);
    metrics_.voice_bundled.fetch_add(voice.frames, std::memory_order_relaxed);
  }
  metrics_.ik_ns.fetch_add(totals.ik_ns, std::memory_order_relaxed);
  metrics_.ik_solves.fetch_add(totals.solved, std::memory_order_relaxed);
  // One buffer per kind for everyone: each member holds a reference until it has written or
  // replaced it. offer_snapshot never runs session code inline, so members_ cannot change here.
  for (auto& m : members_) m.session->offer_snapshot(m.user->wants_hands ? extended : plain);
}

void Room::request_join(std::shared_ptr<RoomMember> member, std::shared_ptr<User> user, uint64_t ticket) {
  net::post(strand_, [self = shared_from_this(), member = std::move(member), user = std::move(user), ticket]() mutable {
    self->do_join(std::move(member), std::move(user), ticket);
  });
}

void Room::do_join(std::shared_ptr<RoomMember> member, std::shared_ptr<User> user, uint64_t ticket) {
  if (!member->alive()) return release_claim();  // closed while the request was on its way
  if (!fenced_to_.empty()) {
    member->post_redirect(serial_, fenced_to_);
    return release_claim();
  }
  if (members_.size() >= settings_.max_users) {
    member->post_join_refused(ticket, protocol::make_error(protocol::protocol_error::room_full,
                                                           "the room is full (" + std::to_string(settings_.max_users) + " users)"));
    return release_claim();
  }
  protocol::Welcome welcome;
  welcome.id = user->id;
  welcome.room = name_;
  welcome.tick_rate = static_cast<uint32_t>(settings_.tick_rate + 0.5);
  for (const auto& m : members_) welcome.peers.push_back(peer_info(*m.user));
  if (user->wants_hands) welcome.features.emplace_back(protocol::kFeatureHands);
  if (user->wants_voice) welcome.features.emplace_back(protocol::kFeatureVoice);
  auto joined = std::make_shared<const std::string>(protocol::to_json(protocol::PeerJoined{peer_info(*user)}));
  // Added first, then told: a session learns it is in the room only once it is.
  user_ptrs_.push_back(user.get());
  count_member(*user, 1);
  members_.push_back({member, user});
  metrics_.users.fetch_add(1, std::memory_order_relaxed);
  member->post_joined(shared_from_this(), ticket, protocol::to_json(welcome));
  broadcast_text(joined, user->id);
  if (stopped_) {
    stopped_ = false;
    next_deadline_ = Clock::now() + period_;
    schedule();
  }
}

void Room::leave(uint32_t user_id) {
  net::post(strand_, [self = shared_from_this(), user_id] { self->do_leave(user_id); });
}

void Room::do_leave(uint32_t user_id) {
  auto it = std::find_if(members_.begin(), members_.end(), [&](const Member& m) { return m.user->id == user_id; });
  if (it == members_.end()) return;
  user_ptrs_.erase(std::find(user_ptrs_.begin(), user_ptrs_.end(), it->user.get()));
  count_member(*it->user, -1);
  members_.erase(it);
  metrics_.users.fetch_sub(1, std::memory_order_relaxed);
  broadcast_text(std::make_shared<const std::string>(protocol::to_json(protocol::PeerLeft{user_id})), user_id);
  release_claim();
}

// The members' features decide which snapshots a tick encodes and where voice rides.
void Room::count_member(const User& user, int delta) {
  hands_members_ += user.wants_hands ? delta : 0;
  if (user.wants_voice) (user.wants_hands ? voice_extended_members_ : voice_plain_members_) += delta;
}

void Room::release_claim() {
  if (claims.fetch_sub(1) == 1 && members_.empty())
    net::post(strand_.get_inner_executor(), [self = shared_from_this()] { self->manager_.room_emptied(self); });
}

void Room::announce_avatar(uint32_t user_id, std::string avatar_id) {
  net::post(strand_, [self = shared_from_this(), user_id, avatar_id = std::move(avatar_id)] {
    auto text = std::make_shared<const std::string>(protocol::to_json(protocol::PeerAvatar{user_id, avatar_id}));
    self->broadcast_text(text, 0);
  });
}

void Room::fence(std::string owner_url) {
  net::post(strand_, [self = shared_from_this(), owner_url = std::move(owner_url)]() mutable {
    self->fenced_to_ = std::move(owner_url);
    for (const auto& m : std::vector<Member>(self->members_)) m.session->post_redirect(self->serial_, self->fenced_to_);
  });
}

void Room::broadcast_text(const std::shared_ptr<const std::string>& text, uint32_t except_id) {
  // A copy: cheap insurance that no future member call can invalidate the iteration.
  const std::vector<Member> members = members_;
  for (const auto& m : members)
    if (m.user->id != except_id) m.session->post_text(serial_, text);
}

void Room::drop_members_after_stop() {
  user_ptrs_.clear();
  hands_members_ = voice_plain_members_ = voice_extended_members_ = 0;
  members_.clear();
}

}  // namespace embody::server
