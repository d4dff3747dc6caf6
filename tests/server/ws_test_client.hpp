// A blocking WebSocket (and HTTP) client for integration tests: real sockets, timeouts on every
// wait, so a broken server fails a test instead of hanging it.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace embody::test {

struct WsMessage {
  bool binary = false;
  std::string data;
  std::span<const uint8_t> bytes() const {
    return {reinterpret_cast<const uint8_t*>(data.data()), data.size()};
  }
};

struct HttpResult {
  int status = 0;
  std::string content_type;
  std::string body;
  std::string send_error;  // http_post: the request could not be sent whole (the server cut it off)
};

HttpResult http_get(uint16_t port, const std::string& target, const std::string& origin = "");
// A POST of `body` with `content_type` (empty: no such header) and extra header lines; chunked:
// the body as chunks of 64 KB without a Content-Length. Waits up to `timeout` for the answer.
struct HttpPost {
  std::string target, content_type, body;
  std::vector<std::pair<std::string, std::string>> headers;
  bool chunked = false;
  std::chrono::milliseconds timeout = std::chrono::seconds(30);
};
HttpResult http_post(uint16_t port, const HttpPost& post);
// The same over TLS, trusting only the certificate in `ca_file` and checking that it names
// localhost (as a browser would); throws when the handshake or the check fails.
HttpResult https_get(uint16_t port, const std::string& target, const std::string& ca_file);

class WsClient {
 public:
  WsClient();
  ~WsClient();
  WsClient(WsClient&&) noexcept;
  WsClient& operator=(WsClient&&) noexcept;
  // Connects to ws://127.0.0.1:port/ws; throws on failure.
  void connect(uint16_t port, const std::string& target = "/ws", const std::string& origin = "");
  // The same from the local address `from` (the socket is bound to it before connecting: on
  // Linux loopback answers all of 127/8, so 127.0.0.2 is another client address).
  void connect_from(const std::string& from, uint16_t port, const std::string& target = "/ws");
  // Connects to wss://localhost:port/ws over 127.0.0.1, trusting only the certificate in
  // `ca_file` and checking that it names localhost; throws on failure.
  void connect_tls(uint16_t port, const std::string& ca_file, const std::string& target = "/ws");
  void send_text(const std::string& text);
  void send_binary(std::span<const uint8_t> bytes);
  // The next message within `timeout`, or nullopt (timeout or closed; see closed()).
  std::optional<WsMessage> read(std::chrono::milliseconds timeout = std::chrono::seconds(3));
  // Reads until `pred` holds for a message (returned) or the timeout passes (nullopt).
  std::optional<WsMessage> read_until(const std::function<bool(const WsMessage&)>& pred,
                                      std::chrono::milliseconds timeout = std::chrono::seconds(3));
  // The next text message whose "type" is `type` (others are skipped).
  std::optional<std::string> read_type(const std::string& type, std::chrono::milliseconds timeout = std::chrono::seconds(3));
  bool closed() const;
  uint16_t close_code() const;     // after closed(): the code the server sent (0: none)
  void close();
  // Stops reading without closing: the server's writes back up (slow-consumer tests).
  void drop_without_close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace embody::test
