// One connection speaking HTTP/1.1: serves routes, or upgrades /ws to a WsConnection on the same
// stream. An upgrade takes a WebSocket slot of its address (max-connections-per-ip) and gives its
// HTTP slot back; one refused there keeps the HTTP slot until its refusal has closed. A template
// on the byte stream (PlainStream for http, TlsStream for https, whose handshake the listener has
// already done), instantiated for both in http_session_plain.cpp and http_session_tls.cpp.
#pragma once

#include <chrono>
#include <memory>

#include <boost/beast/http.hpp>
#include <filesystem>
#include <memory>
#include <optional>

#include "net/connection_context.hpp"
#include "net/connection_limiter.hpp"
#include "net/net.hpp"
#include "net/streams.hpp"

namespace embody::server {

template <class Stream>
class HttpSession : public std::enable_shared_from_this<HttpSession<Stream>> {
 public:
  // `slot`: this connection's place under max-http-connections and max-handshakes-per-ip, given
  // back when it ends or becomes a WebSocket.
  HttpSession(Stream&& stream, ConnectionContext ctx, ConnectionSlot slot);
  void run();

 private:
  void do_read();
  void on_header(beast::error_code ec, size_t bytes);
  void on_read(beast::error_code ec, size_t bytes);
  // Routes a request that is not a WebSocket upgrade and writes the answer.
  void answer(const beast::http::request<beast::http::string_body>& req);
  // POST /api/avatars (net/http_upload.hpp's rules): the header checked, the body streamed to a
  // file with the size limit, the file handed to the upload thread, its reply written back.
  void begin_upload();
  void read_upload_body();
  void on_upload_body(beast::error_code ec, size_t bytes);
  void write_json(unsigned status, std::string body, bool keep_alive);
  void on_write(bool keep_alive, beast::error_code ec, size_t bytes);
  void do_close();
  // A lingering close (plain TCP): after our half-close, what the client still sends (the rest
  // of a body we refused) is read and dropped for a moment. Closing with unread bytes would make
  // the kernel answer them with a reset, and a reset throws away the refusal the client has not
  // read yet: it would see "connection reset" instead of 413 too_large.
  void drain_then_close();

  Stream stream_;
  beast::flat_buffer buffer_;
  ConnectionContext ctx_;
  ConnectionSlot slot_;
  std::optional<beast::http::request_parser<beast::http::empty_body>> header_parser_;
  std::optional<beast::http::request_parser<beast::http::string_body>> parser_;
  std::optional<beast::http::request_parser<beast::http::file_body>> upload_parser_;
  std::filesystem::path upload_file_;
  std::shared_ptr<void> response_;  // keeps the response alive while it is written
  std::unique_ptr<char[]> drain_buffer_;                // made only when lingering
  std::chrono::steady_clock::time_point drain_until_;
  size_t drained_ = 0;
};

// Defined and instantiated in http_session.cpp.
extern template class HttpSession<PlainStream>;
extern template class HttpSession<TlsStream>;

}  // namespace embody::server
