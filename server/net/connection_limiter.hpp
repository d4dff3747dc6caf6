// Bounds on the connections that are not (yet) WebSockets: plain HTTP, requests being read,
// upgrades and TLS handshakes under way. A WebSocket has its own bound (max_connections, checked
// by its session); this one keeps a flood of idle or slow sockets (a slowloris, a port scan, one
// address opening thousands) from taking the file descriptors and memory everyone else needs.
//
// acquire() at accept, on the listener's strand; a slot is given back (its destructor) wherever
// the connection ends or becomes a WebSocket, on any thread. The per-address table takes a mutex:
// accept and close only, never the tick path.
#pragma once

#include <boost/asio/ip/address.hpp>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <utility>

namespace embody::server {

class ConnectionLimiter;

// One admitted connection; move-only; gives its place back when destroyed or released.
class ConnectionSlot {
 public:
  ConnectionSlot() = default;
  ConnectionSlot(ConnectionSlot&& other) noexcept
      : limiter_(std::exchange(other.limiter_, nullptr)), address_(other.address_) {}
  ConnectionSlot& operator=(ConnectionSlot&& other) noexcept;
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;
  ~ConnectionSlot() { release(); }
  void release();
  explicit operator bool() const { return limiter_ != nullptr; }

 private:
  friend class ConnectionLimiter;
  ConnectionSlot(ConnectionLimiter* limiter, boost::asio::ip::address address) : limiter_(limiter), address_(address) {}
  ConnectionLimiter* limiter_ = nullptr;
  boost::asio::ip::address address_;
};

enum class Refusal { none, total, per_address };

class ConnectionLimiter {
 public:
  // `gauge` (may be null) follows the number of open slots (for /metrics).
  ConnectionLimiter(size_t max_total, size_t max_per_address, std::atomic<int64_t>* gauge = nullptr)
      : max_total_(max_total), max_per_address_(max_per_address), gauge_(gauge) {}

  // A slot for a new connection from `address`, or an empty one and why not.
  ConnectionSlot acquire(const boost::asio::ip::address& address, Refusal& refusal);
  size_t open() const { return open_.load(std::memory_order_relaxed); }

 private:
  friend class ConnectionSlot;
  void give_back(const boost::asio::ip::address& address);

  const size_t max_total_, max_per_address_;
  std::atomic<int64_t>* gauge_;
  std::atomic<size_t> open_{0};
  std::mutex mutex_;
  std::map<boost::asio::ip::address, size_t> per_address_;
};

}  // namespace embody::server
