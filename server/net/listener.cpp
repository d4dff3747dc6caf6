#include "net/listener.hpp"

#include <spdlog/spdlog.h>

#include "app/config.hpp"
#include "app/metrics.hpp"
#include "net/connection_limiter.hpp"
#include "net/http_session.hpp"
#include "net/streams.hpp"

namespace embody::server {

namespace {

constexpr auto kFirstBackoff = std::chrono::milliseconds(10);
constexpr auto kMaxBackoff = std::chrono::milliseconds(1000);

}  // namespace

void fail(beast::error_code ec, const char* what) {
  if (ec == net::error::operation_aborted || ec == net::error::eof || ec == beast::error::timeout ||
      ec == net::error::connection_reset || ec == net::error::broken_pipe || ec == net::ssl::error::stream_truncated)
    return;
  spdlog::debug("{}: {}", what, ec.message());
}

Listener::Listener(net::io_context& ioc, tcp::endpoint endpoint, const ConnectionContext& ctx, net::ssl::context* tls)
    : ioc_(ioc), acceptor_(net::make_strand(ioc)), backoff_timer_(acceptor_.get_executor()), ctx_(ctx), tls_(tls) {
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
    self->backoff_timer_.cancel();
  });
}

void Listener::do_accept() {
  acceptor_.async_accept(net::make_strand(ioc_), beast::bind_front_handler(&Listener::on_accept, shared_from_this()));
}

void Listener::on_accept(beast::error_code ec, tcp::socket socket) {
  if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;  // stopped
  if (ec) {
    // Out of file descriptors (EMFILE, ENFILE), or the kernel's buffers: accepting again at once
    // fails the same way in a tight loop. Wait, longer each time, until an accept succeeds.
    ctx_.metrics.accept_errors.fetch_add(1, std::memory_order_relaxed);
    backoff_ = std::min<std::chrono::milliseconds>(kMaxBackoff, backoff_.count() ? backoff_ * 2 : kFirstBackoff);
    if (backoff_ == kFirstBackoff) spdlog::warn("accept: {}; backing off", ec.message());
    backoff_timer_.expires_after(backoff_);
    backoff_timer_.async_wait([self = shared_from_this()](beast::error_code wait_ec) {
      if (!wait_ec && self->acceptor_.is_open()) self->do_accept();
    });
    return;
  }
  backoff_ = std::chrono::milliseconds(0);
  beast::error_code ignored;
  const auto remote = socket.remote_endpoint(ignored);
  Refusal refusal = Refusal::none;
  ConnectionSlot slot = ctx_.limiter.acquire(remote.address(), refusal);
  if (!slot) {
    // Closed before a byte is read: an attacker's idle sockets cost one accept each, no more.
    (refusal == Refusal::total ? ctx_.metrics.refused_http_cap : ctx_.metrics.refused_per_ip)
        .fetch_add(1, std::memory_order_relaxed);
    socket.close(ignored);
  } else {
    start(std::move(socket), std::move(slot));
  }
  do_accept();
}

void Listener::start(tcp::socket socket, ConnectionSlot slot) {
  beast::error_code ignored;
  // Small frames at tick rate: never wait to coalesce them.
  socket.set_option(tcp::no_delay(true), ignored);
  if (tls_) return start_tls(std::move(socket), std::move(slot));
  std::make_shared<HttpSession<PlainStream>>(PlainStream(std::move(socket)), ctx_, std::move(slot))->run();
}

void Listener::start_tls(tcp::socket socket, ConnectionSlot slot) {
  // The stream lives in a shared_ptr only while the handshake runs; then the HttpSession owns it.
  auto stream = std::make_shared<TlsStream>(std::move(socket), *tls_);
  auto held = std::make_shared<ConnectionSlot>(std::move(slot));
  beast::get_lowest_layer(*stream).expires_after(std::chrono::milliseconds(ctx_.limits.tls_handshake_timeout_ms));
  stream->async_handshake(net::ssl::stream_base::server, [stream, held, ctx = ctx_](beast::error_code ec) {
    if (ec) {
      // Nothing can be said to a client that does not speak TLS: it only sees the connection go.
      ctx.metrics.tls_handshakes_failed.fetch_add(1, std::memory_order_relaxed);
      spdlog::debug("tls handshake: {}", ec.message());
      return;
    }
    std::make_shared<HttpSession<TlsStream>>(std::move(*stream), ctx, std::move(*held))->run();
  });
}

}  // namespace embody::server
