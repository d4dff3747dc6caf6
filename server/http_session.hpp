// One TCP connection speaking HTTP/1.1: serves routes, or upgrades /ws to a WebSocketSession.
#pragma once

#include <boost/beast/http.hpp>
#include <memory>
#include <optional>

#include "net.hpp"
#include "server_state.hpp"

namespace embody::server {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, ServerState& state);
  void run();

 private:
  void do_read();
  void on_read(beast::error_code ec, size_t bytes);
  void on_write(bool keep_alive, beast::error_code ec, size_t bytes);
  void do_close();

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  ServerState& state_;
  std::optional<beast::http::request_parser<beast::http::string_body>> parser_;
  std::shared_ptr<void> response_;  // keeps the response alive while it is written
};

}  // namespace embody::server
