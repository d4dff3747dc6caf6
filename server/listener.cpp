#include "listener.hpp"

#include <spdlog/spdlog.h>

#include "http_session.hpp"
#include "streams.hpp"

namespace embody::server {

void fail(beast::error_code ec, const char* what) {
  if (ec == net::error::operation_aborted || ec == net::error::eof || ec == beast::error::timeout ||
      ec == net::error::connection_reset || ec == net::error::broken_pipe || ec == net::ssl::error::stream_truncated)
    return;
  spdlog::debug("{}: {}", what, ec.message());
}

Listener::Listener(net::io_context& ioc, tcp::endpoint endpoint, ServerState& state, net::ssl::context* tls)
    : ioc_(ioc), acceptor_(net::make_strand(ioc)), state_(state), tls_(tls) {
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
    if (tls_) start_tls(std::move(socket));
    else std::make_shared<HttpSession<PlainStream>>(PlainStream(std::move(socket)), state_)->run();
  }
  if (acceptor_.is_open()) do_accept();
}

void Listener::start_tls(tcp::socket socket) {
  // The stream lives in a shared_ptr only while the handshake runs; then the HttpSession owns it.
  auto stream = std::make_shared<TlsStream>(std::move(socket), *tls_);
  beast::get_lowest_layer(*stream).expires_after(std::chrono::milliseconds(state_.config.limits.tls_handshake_timeout_ms));
  stream->async_handshake(net::ssl::stream_base::server, [stream, &state = state_](beast::error_code ec) {
    if (ec) {
      // Nothing can be said to a client that does not speak TLS: it only sees the connection go.
      state.metrics.tls_handshakes_failed.fetch_add(1, std::memory_order_relaxed);
      spdlog::debug("tls handshake: {}", ec.message());
      return;
    }
    std::make_shared<HttpSession<TlsStream>>(std::move(*stream), state)->run();
  });
}

}  // namespace embody::server
