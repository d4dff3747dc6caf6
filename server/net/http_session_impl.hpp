// HttpSession's member definitions, included by exactly the two files that instantiate it
// (http_session_plain.cpp, http_session_tls.cpp): one stream type per translation unit, so the two
// heaviest instantiations of the build compile side by side instead of one after the other.
#pragma once

#include "net/http_session.hpp"

#include <boost/beast/websocket.hpp>
#include <chrono>
#include <type_traits>

#include "avatars/avatar_registry.hpp"
#include "app/config.hpp"
#include "app/metrics.hpp"
#include "net/http_routes.hpp"
#include "net/http_upload.hpp"
#include "net/origin_check.hpp"
#include "net/ws_connection.hpp"
#include <embody/protocol/protocol_error.hpp>

namespace embody::server {

namespace http = beast::http;

inline constexpr size_t kDrainChunk = 16 * 1024;

template <class Stream>
HttpSession<Stream>::HttpSession(Stream&& stream, ConnectionContext ctx, ConnectionSlot slot)
    : stream_(std::move(stream)), ctx_(ctx), slot_(std::move(slot)) {}

template <class Stream>
void HttpSession<Stream>::run() {
  net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::do_read, this->shared_from_this()));
}

// The header first: an upload's body goes to a file with its own limit, any other request's
// into memory, at most 16 KB.
template <class Stream>
void HttpSession<Stream>::do_read() {
  header_parser_.emplace();
  header_parser_->header_limit(8 * 1024);
  // No body limit on the header alone (Beast's default, 1 MiB, refused a declared 2.8 MB upload
  // before its route was known): each route sets its own once the body parser takes over.
  header_parser_->body_limit(boost::none);
  beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(30));
  http::async_read_header(stream_, buffer_, *header_parser_,
                          beast::bind_front_handler(&HttpSession::on_header, this->shared_from_this()));
}

template <class Stream>
void HttpSession<Stream>::on_header(beast::error_code ec, size_t) {
  if (ec == http::error::end_of_stream) return do_close();
  if (ec) return fail(ec, "http read");
  if (is_upload(header_parser_->get()) && ctx_.site.uploads) return begin_upload();
  parser_.emplace(std::move(*header_parser_));
  header_parser_.reset();
  parser_->body_limit(16 * 1024);
  http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, this->shared_from_this()));
}

template <class Stream>
void HttpSession<Stream>::begin_upload() {
  AvatarUploads& uploads = *ctx_.site.uploads;
  ctx_.metrics.http_requests.fetch_add(1, std::memory_order_relaxed);
  const auto& h = header_parser_->get();
  const auto wall = std::chrono::system_clock::now().time_since_epoch();
  if (auto refused = check_upload_token(h, ctx_.session.auth_secret, uploads, std::chrono::duration_cast<std::chrono::seconds>(wall).count()))
    return write_json(refused->status, std::move(refused->body), false);
  const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  std::optional<uint64_t> declared;
  if (auto n = header_parser_->content_length()) declared = *n;
  if (auto refused = uploads.admit(h[http::field::content_type], declared, slot_.group(), now))
    return write_json(refused->status, std::move(refused->body), false);  // the body is never read: close after
  upload_parser_.emplace(std::move(*header_parser_));
  header_parser_.reset();
  upload_parser_->body_limit(uploads.settings().max_bytes);  // counted as it streams, chunked or not
  upload_file_ = uploads.incoming_path();
  beast::error_code ec;
  upload_parser_->get().body().open(upload_file_.c_str(), beast::file_mode::write, ec);
  if (ec) return write_json(500, uploads.refuse(500, "storage", "cannot store the upload: " + ec.message()).body, false);
  // A slow sender has two minutes for the whole body; it holds one HTTP connection, nothing else.
  beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(120));
  const std::string_view expect = upload_parser_->get()[http::field::expect];
  if (beast::iequals(expect, "100-continue")) {
    auto cont = std::make_shared<http::response<http::empty_body>>(http::status::continue_, upload_parser_->get().version());
    response_ = cont;
    http::async_write(stream_, *cont, [self = this->shared_from_this()](beast::error_code wec, size_t) {
      self->response_.reset();
      if (wec) return fail(wec, "http write");
      self->read_upload_body();
    });
    return;
  }
  read_upload_body();
}

template <class Stream>
void HttpSession<Stream>::read_upload_body() {
  http::async_read(stream_, buffer_, *upload_parser_,
                   beast::bind_front_handler(&HttpSession::on_upload_body, this->shared_from_this()));
}

template <class Stream>
void HttpSession<Stream>::on_upload_body(beast::error_code ec, size_t) {
  AvatarUploads& uploads = *ctx_.site.uploads;
  auto req = upload_parser_->release();
  upload_parser_.reset();
  req.body().close();  // flushed and closed before the upload thread opens it
  if (ec) {
    std::error_code rm;
    std::filesystem::remove(upload_file_, rm);
    if (ec == http::error::body_limit)
      return write_json(413, uploads.refuse(413, "too_large", "the body passed max-avatar-bytes (" +
                                                                  std::to_string(uploads.settings().max_bytes) + ")").body,
                        false);
    uploads.refuse(400, "incomplete", "the body did not arrive: " + ec.message());
    return fail(ec, "upload read");
  }
  beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(60));  // loading and classifying
  const bool keep_alive = req.keep_alive();
  uploads.submit({upload_file_, query_param(req.target(), "name")},
                 [self = this->shared_from_this(), keep_alive](UploadReply reply) {
                   // On the upload thread: the reply is written on the connection's own executor.
                   net::post(self->stream_.get_executor(), [self, keep_alive, reply = std::move(reply)]() mutable {
                     self->write_json(reply.status, std::move(reply.body), keep_alive);
                   });
                 });
}

template <class Stream>
void HttpSession<Stream>::write_json(unsigned status, std::string body, bool keep_alive) {
  auto res = std::make_shared<HttpResponse>(static_cast<http::status>(status), 11);
  res->set(http::field::server, "embody");
  res->set(http::field::content_type, "application/json");
  res->set(http::field::cache_control, "no-store");
  res->keep_alive(keep_alive);
  res->body() = std::move(body);
  res->body() += "\n";
  res->prepare_payload();
  response_ = res;
  http::async_write(stream_, *res, beast::bind_front_handler(&HttpSession::on_write, this->shared_from_this(), keep_alive));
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
      // session keys) over as it is, and the slot: its address's WebSocket slot (the HTTP one is
      // given back), or, past max-connections-per-ip, the HTTP slot it came with, held while the
      // session says too_many_connections and closes.
      beast::get_lowest_layer(stream_).expires_never();
      Refusal refusal = Refusal::none;
      if (ConnectionSlot ws_slot = ctx_.limiter.acquire_websocket(slot_.group(), refusal)) slot_ = std::move(ws_slot);
      std::make_shared<WsConnection<Stream>>(std::move(stream_), ctx_, std::move(slot_))->run(std::move(req));
      return;
    }
  }
  // In a cluster, an entry this node lacks may be an upload of another node: fetched from the
  // shared store (on the upload thread) before it is answered.
  AvatarUploads* uploads = ctx_.site.uploads;
  if (auto id = catalog_entry_id(req); id && uploads && uploads->shares() && !ctx_.site.avatars->find(*id)) {
    auto held = std::make_shared<HttpRequest>(std::move(req));
    ctx_.metrics.avatar_fetches.fetch_add(1, std::memory_order_relaxed);
    uploads->fetch(*id, [self = this->shared_from_this(), held](bool) {
      net::post(self->stream_.get_executor(), [self, held] { self->answer(*held); });
    });
    return;
  }
  answer(req);
}

template <class Stream>
void HttpSession<Stream>::answer(const HttpRequest& req) {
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
    if (ec) return;
    drain_until_ = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    drain_buffer_ = std::make_unique<char[]>(kDrainChunk);
    drain_then_close();
  }
}

template <class Stream>
void HttpSession<Stream>::drain_then_close() {
  if constexpr (!std::is_same_v<Stream, TlsStream>) {
    // Bounded in time and in bytes: a client that keeps sending after 2 s or 64 MiB is cut off.
    if (drained_ > (64u << 20) || std::chrono::steady_clock::now() >= drain_until_) {
      beast::error_code ec;
      stream_.socket().close(ec);
      return;
    }
    stream_.expires_at(drain_until_);
    stream_.async_read_some(net::buffer(drain_buffer_.get(), kDrainChunk),
                            [self = this->shared_from_this()](beast::error_code ec, size_t n) {
                              self->drained_ += n;
                              if (ec) {  // end of stream (the client is done), the deadline, or an error
                                beast::error_code ignored;
                                self->stream_.socket().close(ignored);
                                return;
                              }
                              self->drain_then_close();
                            });
  }
}

}  // namespace embody::server
