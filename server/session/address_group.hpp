// The unit every per-address limit counts by (HTTP connections, WebSockets, rooms created and
// uploads a minute): an IPv4 address, or an IPv6 /64. A /64 is the smallest prefix a network hands
// one subscriber (RFC 6177), and a host may use any of its 2^64 addresses, so counting IPv6 by
// whole addresses would limit nobody. An IPv4-mapped IPv6 address (::ffff:a.b.c.d, what a
// dual-stack socket reports for an IPv4 peer) is its IPv4 address.
//
// Header-only: the app library (uploads) uses it as well as net/ and session/. A value type, 16
// bytes, ordered and hashable; nothing here can fail.
#pragma once

#include <array>
#include <boost/asio/ip/address.hpp>
#include <compare>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace embody::server {

class AddressGroup {
 public:
  // The group of `::`: what an address that could not be read counts as.
  AddressGroup() = default;

  static AddressGroup of(const boost::asio::ip::address& address) {
    AddressGroup g;
    if (address.is_v4()) {
      g.set_v4(address.to_v4().to_bytes());
      return g;
    }
    const auto v6 = address.to_v6();
    if (v6.is_v4_mapped()) {
      g.set_v4(boost::asio::ip::make_address_v4(boost::asio::ip::v4_mapped, v6).to_bytes());
      return g;
    }
    const auto bytes = v6.to_bytes();
    std::memcpy(g.bytes_.data(), bytes.data(), 8);  // the /64; the interface identifier stays zero
    return g;
  }

  bool is_v4() const { return bytes_[10] == 0xff && bytes_[11] == 0xff && prefix_is_zero(10); }

  // "203.0.113.7" or "2001:db8:1:2::/64" (for logs and messages).
  std::string to_string() const {
    if (is_v4()) {
      boost::asio::ip::address_v4::bytes_type b;
      std::memcpy(b.data(), bytes_.data() + 12, 4);
      return boost::asio::ip::address_v4(b).to_string();
    }
    boost::asio::ip::address_v6::bytes_type b{};
    std::memcpy(b.data(), bytes_.data(), 8);
    return boost::asio::ip::address_v6(b).to_string() + "/64";
  }

  auto operator<=>(const AddressGroup&) const = default;

  size_t hash() const {
    uint64_t hi, lo;
    std::memcpy(&hi, bytes_.data(), 8);
    std::memcpy(&lo, bytes_.data() + 8, 8);
    // splitmix64's finaliser over both halves: the low bytes of an IPv4 address spread too.
    uint64_t x = hi ^ (lo * 0x9e3779b97f4a7c15ull);
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return static_cast<size_t>(x ^ (x >> 31));
  }

 private:
  // IPv4: ::ffff:a.b.c.d. IPv6: the first 8 bytes, the last 8 zero. Bytes 10-11 tell them apart
  // (never 0xffff in an IPv6 group), so no IPv4 group equals an IPv6 one.
  void set_v4(const boost::asio::ip::address_v4::bytes_type& b) {
    bytes_[10] = bytes_[11] = 0xff;
    std::memcpy(bytes_.data() + 12, b.data(), 4);
  }
  bool prefix_is_zero(size_t n) const {
    for (size_t i = 0; i < n; ++i)
      if (bytes_[i]) return false;
    return true;
  }

  std::array<uint8_t, 16> bytes_{};
};

struct AddressGroupHash {
  size_t operator()(const AddressGroup& g) const noexcept { return g.hash(); }
};

}  // namespace embody::server
