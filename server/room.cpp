#include "room.hpp"

#include <spdlog/spdlog.h>

#include "cluster_directory.hpp"
#include "message_json.hpp"
#include "room_manager.hpp"
#include "room_snapshot.hpp"
#include "server_state.hpp"
#include "client_session.hpp"

namespace embody::server {

namespace {

using Clock = std::chrono::steady_clock;

protocol::PeerInfo peer_info(const User& u) {
  const Avatar* a = u.avatar.load(std::memory_order_acquire);
  return {u.id, u.name, a ? a->id : std::string()};
}

}  // namespace

Room::Room(net::io_context& ioc, ServerState& state, std::string name)
    : strand_(net::make_strand(ioc)), timer_(strand_), state_(state), name_(std::move(name)) {
  period_ = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / state.config.tick_rate));
  members_.reserve(state.config.limits.max_users_per_room);
  user_ptrs_.reserve(state.config.limits.max_users_per_room);
}

void Room::start() {
  net::dispatch(strand_, [self = shared_from_this()] {
    self->next_deadline_ = Clock::now() + self->period_;
    self->schedule();
  });
}

void Room::schedule() {
  timer_.expires_at(next_deadline_);
  timer_.async_wait([self = shared_from_this()](beast::error_code ec) { self->on_tick(ec); });
}

void Room::on_tick(beast::error_code ec) {
  if (ec || stopped_) return;
  const auto started = Clock::now();
  tick(std::chrono::duration<float>(period_).count());
  const auto finished = Clock::now();
  state_.metrics.tick_seconds.observe(std::chrono::duration<double>(finished - started).count());
  state_.metrics.ticks.fetch_add(1, std::memory_order_relaxed);
  // Absolute deadlines: a late tick does not push every later one back. A tick that finishes
  // past the next deadline is an overrun; the missed deadlines are skipped, not run in a burst.
  next_deadline_ += period_;
  if (finished > next_deadline_) {
    state_.metrics.tick_overruns.fetch_add(1, std::memory_order_relaxed);
    while (next_deadline_ < finished) next_deadline_ += period_;
  }
  if (members_.empty()) {
    stopped_ = true;  // the manager drops an empty room; a new join makes a new one
    return;
  }
  schedule();
}

void Room::tick(float dt) {
  if (members_.empty()) return;
  ++tick_number_;
  SnapshotBuffer* buffer = pool_.acquire(protocol::snapshot_capacity(members_.size()));
  writer_.reset(std::span<uint8_t>(buffer->data(), buffer->capacity()));
  TickTotals totals;
  auto bytes = build_room_snapshot(user_ptrs_, tick_number_, dt, writer_, entry_, totals);
  buffer->set_size(bytes.size());
  state_.metrics.ik_ns.fetch_add(totals.ik_ns, std::memory_order_relaxed);
  state_.metrics.ik_solves.fetch_add(totals.solved, std::memory_order_relaxed);
  // One buffer for everyone: each recipient holds a reference until it has written or replaced it.
  for (auto& m : members_) {
    buffer->retain();
    m.session->offer_snapshot(buffer);
  }
  buffer->release();
}

void Room::join(std::shared_ptr<ClientSession> session, std::shared_ptr<User> user) {
  net::dispatch(strand_, [self = shared_from_this(), session = std::move(session), user = std::move(user)]() mutable {
    if (self->members_.size() >= self->state_.config.limits.max_users_per_room) {
      self->claims.fetch_sub(1);
      session->refuse_join(protocol::make_error(protocol::protocol_error::room_full,
                                                "room '" + self->name_ + "' is full (" +
                                                    std::to_string(self->state_.config.limits.max_users_per_room) + " users)"));
      self->state_.rooms->remove_if_empty(self);
      return;
    }
    protocol::Welcome welcome;
    welcome.id = user->id;
    welcome.room = self->name_;
    welcome.tick_rate = static_cast<uint32_t>(self->state_.config.tick_rate + 0.5);
    for (const auto& m : self->members_) welcome.peers.push_back(peer_info(*m.user));
    session->joined(self, protocol::to_json(welcome));
    auto joined = std::make_shared<const std::string>(protocol::to_json(protocol::PeerJoined{peer_info(*user)}));
    self->broadcast_text(joined, user->id);
    self->user_ptrs_.push_back(user.get());
    self->members_.push_back({std::move(session), std::move(user)});
    self->state_.metrics.users.fetch_add(1, std::memory_order_relaxed);
    if (self->stopped_) {
      self->stopped_ = false;
      self->next_deadline_ = Clock::now() + self->period_;
      self->schedule();
    }
  });
}

void Room::leave(uint32_t user_id) {
  net::dispatch(strand_, [self = shared_from_this(), user_id] {
    auto it = std::find_if(self->members_.begin(), self->members_.end(),
                           [&](const Member& m) { return m.user->id == user_id; });
    if (it == self->members_.end()) return;
    self->user_ptrs_.erase(std::find(self->user_ptrs_.begin(), self->user_ptrs_.end(), it->user.get()));
    self->members_.erase(it);
    self->claims.fetch_sub(1);
    self->state_.metrics.users.fetch_sub(1, std::memory_order_relaxed);
    auto left = std::make_shared<const std::string>(protocol::to_json(protocol::PeerLeft{user_id}));
    self->broadcast_text(left, user_id);
    if (self->members_.empty()) self->state_.rooms->remove_if_empty(self);
  });
}

void Room::announce_avatar(uint32_t user_id, std::string avatar_id) {
  net::dispatch(strand_, [self = shared_from_this(), user_id, avatar_id = std::move(avatar_id)] {
    auto text = std::make_shared<const std::string>(protocol::to_json(protocol::PeerAvatar{user_id, avatar_id}));
    self->broadcast_text(text, 0);
  });
}

void Room::broadcast_text(const std::shared_ptr<const std::string>& text, uint32_t except_id) {
  for (const auto& m : members_)
    if (m.user->id != except_id) m.session->send_text(text);
}

std::shared_ptr<Room> RoomManager::get_or_create(const std::string& name) {
  std::lock_guard lock(mutex_);
  auto it = rooms_.find(name);
  if (it == rooms_.end()) {
    if (rooms_.size() >= state_.config.limits.max_rooms) return nullptr;
    auto room = std::make_shared<Room>(ioc_, state_, name);
    it = rooms_.emplace(name, room).first;
    state_.metrics.rooms.fetch_add(1, std::memory_order_relaxed);
    room->start();
  }
  it->second->claims.fetch_add(1);
  return it->second;
}

void RoomManager::remove_if_empty(const std::shared_ptr<Room>& room) {
  std::lock_guard lock(mutex_);
  if (room->claims.load() > 0) return;
  auto it = rooms_.find(room->name());
  if (it != rooms_.end() && it->second == room) {
    rooms_.erase(it);
    state_.metrics.rooms.fetch_sub(1, std::memory_order_relaxed);
    if (state_.cluster) state_.cluster->release(room->name());
  }
}

bool RoomManager::hosts(const std::string& name) const {
  std::lock_guard lock(mutex_);
  return rooms_.count(name) > 0;
}

void Room::drop_members_after_stop() {
  user_ptrs_.clear();
  members_.clear();
}

void RoomManager::drop_all_after_stop() {
  std::lock_guard lock(mutex_);
  for (auto& [name, room] : rooms_) room->drop_members_after_stop();
  rooms_.clear();
}

size_t RoomManager::size() const {
  std::lock_guard lock(mutex_);
  return rooms_.size();
}

}  // namespace embody::server
