// Accepts TCP connections and starts an HttpSession on its own strand for each.
#pragma once

#include <memory>

#include "net.hpp"
#include "server_state.hpp"

namespace embody::server {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(net::io_context& ioc, tcp::endpoint endpoint, ServerState& state);
  void run() { do_accept(); }
  void stop();
  uint16_t port() const { return port_; }

 private:
  void do_accept();
  void on_accept(beast::error_code ec, tcp::socket socket);

  net::io_context& ioc_;
  tcp::acceptor acceptor_;
  ServerState& state_;
  uint16_t port_ = 0;
};

}  // namespace embody::server
