#include "net/connection_limiter.hpp"

namespace embody::server {

ConnectionSlot& ConnectionSlot::operator=(ConnectionSlot&& other) noexcept {
  if (this != &other) {
    release();
    limiter_ = std::exchange(other.limiter_, nullptr);
    address_ = other.address_;
  }
  return *this;
}

void ConnectionSlot::release() {
  if (auto* l = std::exchange(limiter_, nullptr)) l->give_back(address_);
}

ConnectionSlot ConnectionLimiter::acquire(const boost::asio::ip::address& address, Refusal& refusal) {
  std::lock_guard lock(mutex_);
  if (open_.load(std::memory_order_relaxed) >= max_total_) {
    refusal = Refusal::total;
    return {};
  }
  size_t& mine = per_address_[address];
  if (mine >= max_per_address_) {
    refusal = Refusal::per_address;
    return {};
  }
  ++mine;
  open_.fetch_add(1, std::memory_order_relaxed);
  if (gauge_) gauge_->fetch_add(1, std::memory_order_relaxed);
  refusal = Refusal::none;
  return ConnectionSlot(this, address);
}

void ConnectionLimiter::give_back(const boost::asio::ip::address& address) {
  std::lock_guard lock(mutex_);
  open_.fetch_sub(1, std::memory_order_relaxed);
  if (gauge_) gauge_->fetch_sub(1, std::memory_order_relaxed);
  auto it = per_address_.find(address);
  if (it != per_address_.end() && --it->second == 0) per_address_.erase(it);
}

}  // namespace embody::server
