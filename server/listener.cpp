#include "listener.hpp"

#include <spdlog/spdlog.h>

#include "http_session.hpp"

namespace embody::server {

void fail(beast::error_code ec, const char* what) {
  if (ec == net::error::operation_aborted || ec == net::error::eof || ec == beast::error::timeout ||
      ec == net::error::connection_reset || ec == net::error::broken_pipe)
    return;
  spdlog::debug("{}: {}", what, ec.message());
}

Listener::Listener(net::io_context& ioc, tcp::endpoint endpoint, ServerState& state)
    : ioc_(ioc), acceptor_(net::make_strand(ioc)), state_(state) {
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(net::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(net::socket_base::max_listen_connections);
  port_ = acceptor_.local_endpoint().port();
}

void Listener::stop() {
  net::post(acceptor_.get_executor(), [self = shared_from_this()] {
    beast::error_code ec;
    self->acceptor_.close(ec);
  });
}

void Listener::do_accept() {
  acceptor_.async_accept(net::make_strand(ioc_), beast::bind_front_handler(&Listener::on_accept, shared_from_this()));
}

void Listener::on_accept(beast::error_code ec, tcp::socket socket) {
  if (ec) {
    if (ec == net::error::operation_aborted) return;  // stopped
    fail(ec, "accept");
  } else {
    // Small frames at tick rate: never wait to coalesce them.
    socket.set_option(tcp::no_delay(true), ec);
    std::make_shared<HttpSession>(std::move(socket), state_)->run();
  }
  if (acceptor_.is_open()) do_accept();
}

}  // namespace embody::server
