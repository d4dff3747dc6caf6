// HttpSession's member definitions, included by exactly the two files that instantiate it
// (http_session_plain.cpp, http_session_tls.cpp): one stream type per translation unit, so the two
// heaviest instantiations of the build compile side by side instead of one after the other.
#pragma once

#include "net/http_session.hpp"

#include <boost/beast/websocket.hpp>
#include <chrono>
#include <type_traits>

#include "app/config.hpp"
#include "app/metrics.hpp"
#include "net/http_routes.hpp"
#include "net/origin_check.hpp"
#include "net/ws_connection.hpp"
#include <embody/protocol/protocol_error.hpp>

namespace embody::server {

namespace http = beast::http;

template <class Stream>
HttpSession<Stream>::HttpSession(Stream&& stream, ConnectionContext ctx, ConnectionSlot slot)
    : stream_(std::move(stream)), ctx_(ctx), slot_(std::move(slot)) {}

template <class Stream>
void HttpSession<Stream>::run() {
  net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::do_read, this->shared_from_this()));
}

template <class Stream>
void HttpSession<Stream>::do_read() {
  parser_.emplace();
  parser_->header_limit(8 * 1024);
  parser_->body_limit(16 * 1024);  // the server takes no uploads
  beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(30));
  http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, this->shared_from_this()));
}

template <class Stream>
void HttpSession<Stream>::on_read(beast::error_code ec, size_t) {
  if (ec == http::error::end_of_stream) return do_close();
  if (ec) return fail(ec, "http read");
  auto req = parser_->release();
  if (beast::websocket::is_upgrade(req)) {
    std::string_view target = req.target();
    if (target.substr(0, target.find('?')) == "/ws") {
      const std::string_view origin = req[http::field::origin];
      if (!origin_allowed(ctx_.allowed_origins, origin)) {
        // Refused at the upgrade: a page from another site never gets a socket.
        ctx_.metrics.count_error(std::string(protocol::wire_code(protocol::protocol_error::origin_forbidden)));
        auto res = std::make_shared<HttpResponse>(http::status::forbidden, req.version());
        res->set(http::field::content_type, "text/plain; charset=utf-8");
        res->body() = "origin_forbidden: this page's Origin may not connect to this server\n";
        res->keep_alive(false);
        res->prepare_payload();
        response_ = res;
        http::async_write(stream_, *res, beast::bind_front_handler(&HttpSession::on_write, this->shared_from_this(), false));
        return;
      }
      // The WebSocket has its own timeouts from here on; it takes the stream (and, for TLS, the
      // session keys) over as it is.
      beast::get_lowest_layer(stream_).expires_never();
      slot_.release();
      std::make_shared<WsConnection<Stream>>(std::move(stream_), ctx_)->run(std::move(req));
      return;
    }
  }
  Routed routed = route_http(req, ctx_.site);
  if (routed.text) {
    auto res = std::make_shared<HttpResponse>(std::move(*routed.text));
    response_ = res;
    http::async_write(stream_, *res, beast::bind_front_handler(&HttpSession::on_write, this->shared_from_this(), res->keep_alive()));
  } else {
    auto res = std::make_shared<FileResponse>(std::move(*routed.file));
    response_ = res;
    http::async_write(stream_, *res, beast::bind_front_handler(&HttpSession::on_write, this->shared_from_this(), res->keep_alive()));
  }
}

template <class Stream>
void HttpSession<Stream>::on_write(bool keep_alive, beast::error_code ec, size_t) {
  response_.reset();
  if (ec) return fail(ec, "http write");
  if (!keep_alive) return do_close();
  do_read();
}

template <class Stream>
void HttpSession<Stream>::do_close() {
  if constexpr (std::is_same_v<Stream, TlsStream>) {
    // TLS says goodbye with close_notify before the TCP shutdown; a peer that never answers it
    // is cut off by the timeout.
    beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(5));
    stream_.async_shutdown([self = this->shared_from_this()](beast::error_code ec) {
      if (ec && ec != net::ssl::error::stream_truncated) fail(ec, "tls shutdown");
      beast::get_lowest_layer(self->stream_).close();
    });
  } else {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }
}

}  // namespace embody::server
