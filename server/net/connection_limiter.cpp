#include "net/connection_limiter.hpp"

namespace embody::server {

ConnectionSlot& ConnectionSlot::operator=(ConnectionSlot&& other) noexcept {
  if (this != &other) {
    release();
    limiter_ = std::exchange(other.limiter_, nullptr);
    group_ = other.group_;
    kind_ = other.kind_;
  }
  return *this;
}

void ConnectionSlot::release() {
  if (auto* l = std::exchange(limiter_, nullptr)) l->give_back(group_, kind_);
}

ConnectionSlot ConnectionLimiter::acquire(const boost::asio::ip::address& address, Refusal& refusal) {
  const AddressGroup group = AddressGroup::of(address);
  std::lock_guard lock(mutex_);
  if (open_.load(std::memory_order_relaxed) >= max_total_) {
    refusal = Refusal::total;
    return {};
  }
  Held& mine = per_group_[group];
  if (mine.http >= max_per_address_) {
    refusal = Refusal::per_address;
    if (mine.websockets == 0 && mine.http == 0) per_group_.erase(group);
    return {};
  }
  ++mine.http;
  open_.fetch_add(1, std::memory_order_relaxed);
  if (gauge_) gauge_->fetch_add(1, std::memory_order_relaxed);
  refusal = Refusal::none;
  return ConnectionSlot(this, group, SlotKind::http);
}

ConnectionSlot ConnectionLimiter::acquire_websocket(const AddressGroup& group, Refusal& refusal) {
  std::lock_guard lock(mutex_);
  Held& mine = per_group_[group];
  if (mine.websockets >= max_websockets_per_address_) {
    refusal = Refusal::websockets_per_address;
    if (mine.websockets == 0 && mine.http == 0) per_group_.erase(group);
    return {};
  }
  ++mine.websockets;
  refusal = Refusal::none;
  return ConnectionSlot(this, group, SlotKind::websocket);
}

size_t ConnectionLimiter::open_from(const AddressGroup& group, SlotKind kind) const {
  std::lock_guard lock(mutex_);
  auto it = per_group_.find(group);
  if (it == per_group_.end()) return 0;
  return kind == SlotKind::http ? it->second.http : it->second.websockets;
}

void ConnectionLimiter::give_back(const AddressGroup& group, SlotKind kind) {
  std::lock_guard lock(mutex_);
  if (kind == SlotKind::http) {
    open_.fetch_sub(1, std::memory_order_relaxed);
    if (gauge_) gauge_->fetch_sub(1, std::memory_order_relaxed);
  }
  auto it = per_group_.find(group);
  if (it == per_group_.end()) return;
  size_t& held = kind == SlotKind::http ? it->second.http : it->second.websockets;
  if (held) --held;
  if (it->second.http == 0 && it->second.websockets == 0) per_group_.erase(it);
}

}  // namespace embody::server
