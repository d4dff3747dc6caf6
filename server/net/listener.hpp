// Accepts TCP connections and starts an HttpSession on its own strand for each. With a TLS
// context it first runs the server side of the TLS handshake (bounded by
// tls_handshake_timeout_ms) and hands the HttpSession the encrypted stream; a connection whose
// handshake fails (plain http on the TLS port, a port scanner, a stalled client) is dropped there.
//
// Every connection holds a ConnectionSlot from accept until it ends or becomes a WebSocket: past
// max-http-connections in all, or max-handshakes-per-ip from one address, a new connection is
// closed at once. A failed accept (out of file descriptors) waits before the next one, 10 ms
// doubling to 1 s, instead of spinning on the error.
#pragma once

#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <memory>

#include "net/connection_context.hpp"
#include "net/net.hpp"

namespace boost::asio::ssl {
class context;
}

namespace embody::server {

class ConnectionSlot;

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // `tls`: null for plain http/ws; else it must outlive the listener and every connection.
  // `ctx` must outlive the listener; each connection copies it when accepted.
  Listener(net::io_context& ioc, tcp::endpoint endpoint, const ConnectionContext& ctx, net::ssl::context* tls = nullptr);
  void run() { do_accept(); }
  void stop();
  uint16_t port() const { return port_; }

 private:
  void do_accept();
  void on_accept(beast::error_code ec, tcp::socket socket);
  void start(tcp::socket socket, ConnectionSlot slot);
  void start_tls(tcp::socket socket, ConnectionSlot slot);

  net::io_context& ioc_;
  tcp::acceptor acceptor_;
  net::steady_timer backoff_timer_;
  std::chrono::milliseconds backoff_{0};
  const ConnectionContext& ctx_;
  net::ssl::context* tls_;
  uint16_t port_ = 0;
};

}  // namespace embody::server
