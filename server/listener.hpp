// Accepts TCP connections and starts an HttpSession on its own strand for each. With a TLS
// context it first runs the server side of the TLS handshake (bounded by
// tls_handshake_timeout_ms) and hands the HttpSession the encrypted stream; a connection whose
// handshake fails (plain http on the TLS port, a port scanner, a stalled client) is dropped there.
#pragma once

#include <memory>

#include "net.hpp"
#include "server_state.hpp"

namespace boost::asio::ssl {
class context;
}

namespace embody::server {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // `tls`: null for plain http/ws; else it must outlive the listener and every connection.
  Listener(net::io_context& ioc, tcp::endpoint endpoint, ServerState& state, net::ssl::context* tls = nullptr);
  void run() { do_accept(); }
  void stop();
  uint16_t port() const { return port_; }

 private:
  void do_accept();
  void on_accept(beast::error_code ec, tcp::socket socket);
  void start_tls(tcp::socket socket);

  net::io_context& ioc_;
  tcp::acceptor acceptor_;
  ServerState& state_;
  net::ssl::context* tls_;
  uint16_t port_ = 0;
};

}  // namespace embody::server
