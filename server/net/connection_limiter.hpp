// Bounds on connections per address group (session/address_group.hpp: an IPv4 address or an IPv6
// /64) and in all:
// - HTTP: the connections that are not (yet) WebSockets: plain HTTP, requests being read, upgrades
//   and TLS handshakes under way, at most max_total in all and max_per_address from one group at
//   once. They keep a flood of idle or slow sockets (a slowloris, a port scan, one address opening
//   thousands) from taking the file descriptors and memory everyone else needs.
// - WebSockets: at most max_websockets_per_address open from one group (max-connections-per-ip),
//   so that one address cannot take all of max-connections. Their total has its own bound
//   (max_connections, checked by the session).
//
// acquire() at accept, on the listener's strand; acquire_websocket() at the upgrade, before the
// HTTP slot is given back (an upgrade refused here keeps its HTTP slot until it has closed, so that
// refused upgrades still count against max_per_address). A slot is given back (its destructor, or
// release) wherever the connection ends, on any thread. The per-group table takes a mutex: accept,
// upgrade and close only, never the tick path.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <unordered_map>
#include <utility>

#include "session/address_group.hpp"

namespace embody::server {

class ConnectionLimiter;

enum class SlotKind : uint8_t { http, websocket };

// One admitted connection; move-only; gives its place back when destroyed or released.
class ConnectionSlot {
 public:
  ConnectionSlot() = default;
  ConnectionSlot(ConnectionSlot&& other) noexcept
      : limiter_(std::exchange(other.limiter_, nullptr)), group_(other.group_), kind_(other.kind_) {}
  ConnectionSlot& operator=(ConnectionSlot&& other) noexcept;
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;
  ~ConnectionSlot() { release(); }
  void release();
  explicit operator bool() const { return limiter_ != nullptr; }
  // The group the slot counts against (also after release).
  const AddressGroup& group() const { return group_; }
  SlotKind kind() const { return kind_; }

 private:
  friend class ConnectionLimiter;
  ConnectionSlot(ConnectionLimiter* limiter, const AddressGroup& group, SlotKind kind)
      : limiter_(limiter), group_(group), kind_(kind) {}
  ConnectionLimiter* limiter_ = nullptr;
  AddressGroup group_;
  SlotKind kind_ = SlotKind::http;
};

enum class Refusal { none, total, per_address, websockets_per_address };

class ConnectionLimiter {
 public:
  // `gauge` (may be null) follows the number of open HTTP slots (for /metrics).
  ConnectionLimiter(size_t max_total, size_t max_per_address, size_t max_websockets_per_address,
                    std::atomic<int64_t>* gauge = nullptr)
      : max_total_(max_total), max_per_address_(max_per_address),
        max_websockets_per_address_(max_websockets_per_address), gauge_(gauge) {}

  // An HTTP slot for a new connection from `address`, or an empty one and why not (total,
  // per_address).
  ConnectionSlot acquire(const boost::asio::ip::address& address, Refusal& refusal);
  // A WebSocket slot for `group`, or an empty one (websockets_per_address).
  ConnectionSlot acquire_websocket(const AddressGroup& group, Refusal& refusal);
  size_t open() const { return open_.load(std::memory_order_relaxed); }
  // What `group` holds now (tests, logs).
  size_t open_from(const AddressGroup& group, SlotKind kind) const;
  size_t max_websockets_per_address() const { return max_websockets_per_address_; }

 private:
  friend class ConnectionSlot;
  struct Held {
    size_t http = 0, websockets = 0;
  };
  void give_back(const AddressGroup& group, SlotKind kind);

  const size_t max_total_, max_per_address_, max_websockets_per_address_;
  std::atomic<int64_t>* gauge_;
  std::atomic<size_t> open_{0};  // HTTP slots
  mutable std::mutex mutex_;
  std::unordered_map<AddressGroup, Held, AddressGroupHash> per_group_;  // only groups holding a slot
};

}  // namespace embody::server
