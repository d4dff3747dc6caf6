#include "ws_test_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace embody::test {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

HttpResult http_get(uint16_t port, const std::string& target, const std::string& origin) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.expires_after(std::chrono::seconds(5));
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  beast::http::request<beast::http::empty_body> req{beast::http::verb::get, target, 11};
  req.set(beast::http::field::host, "127.0.0.1");
  if (!origin.empty()) req.set(beast::http::field::origin, origin);
  beast::http::write(stream, req);
  beast::flat_buffer buffer;
  beast::http::response_parser<beast::http::string_body> parser;
  parser.body_limit(64 << 20);
  beast::http::read(stream, buffer, parser);
  auto res = parser.release();
  HttpResult out;
  out.status = static_cast<int>(res.result_int());
  out.content_type = std::string(res[beast::http::field::content_type]);
  out.body = std::move(res.body());
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  return out;
}

struct WsClient::Impl {
  net::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  beast::flat_buffer buffer;
  bool is_closed = false;
  uint16_t code = 0;
};

WsClient::WsClient() : impl_(std::make_unique<Impl>()) {}
WsClient::~WsClient() = default;
WsClient::WsClient(WsClient&&) noexcept = default;
WsClient& WsClient::operator=(WsClient&&) noexcept = default;

void WsClient::connect(uint16_t port, const std::string& target, const std::string& origin) {
  auto& s = beast::get_lowest_layer(impl_->ws);
  s.expires_after(std::chrono::seconds(5));
  s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  s.socket().set_option(tcp::no_delay(true));
  if (!origin.empty())
    impl_->ws.set_option(websocket::stream_base::decorator(
        [origin](websocket::request_type& req) { req.set(beast::http::field::origin, origin); }));
  impl_->ws.handshake("127.0.0.1:" + std::to_string(port), target);
  s.expires_never();
  impl_->ws.read_message_max(16 << 20);
}

void WsClient::send_text(const std::string& text) {
  impl_->ws.text(true);
  impl_->ws.write(net::buffer(text));
}

void WsClient::send_binary(std::span<const uint8_t> bytes) {
  impl_->ws.binary(true);
  impl_->ws.write(net::buffer(bytes.data(), bytes.size()));
}

std::optional<WsMessage> WsClient::read(std::chrono::milliseconds timeout) {
  if (impl_->is_closed) return std::nullopt;
  std::optional<WsMessage> out;
  bool done = false;
  impl_->buffer.clear();
  impl_->ws.async_read(impl_->buffer, [&](beast::error_code ec, size_t) {
    done = true;
    if (ec) {
      impl_->is_closed = true;
      impl_->code = static_cast<uint16_t>(impl_->ws.reason().code);
      return;
    }
    WsMessage m;
    m.binary = impl_->ws.got_binary();
    m.data = beast::buffers_to_string(impl_->buffer.data());
    out = std::move(m);
  });
  impl_->ioc.restart();
  impl_->ioc.run_for(timeout);
  if (!done) {
    // Abandon the read: cancel it and let the handler run so the stream stays usable.
    beast::get_lowest_layer(impl_->ws).cancel();
    impl_->ioc.restart();
    impl_->ioc.run_for(std::chrono::milliseconds(500));
    if (impl_->is_closed && impl_->code == 0) impl_->is_closed = false;  // only a cancel, not a close
    return std::nullopt;
  }
  return out;
}

std::optional<WsMessage> WsClient::read_until(const std::function<bool(const WsMessage&)>& pred,
                                              std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    auto m = read(left);
    if (!m) return std::nullopt;
    if (pred(*m)) return m;
  }
}

std::optional<std::string> WsClient::read_type(const std::string& type, std::chrono::milliseconds timeout) {
  auto m = read_until(
      [&](const WsMessage& m) {
        if (m.binary) return false;
        auto j = nlohmann::json::parse(m.data, nullptr, false);
        return j.is_object() && j.value("type", "") == type;
      },
      timeout);
  if (!m) return std::nullopt;
  return m->data;
}

bool WsClient::closed() const { return impl_->is_closed; }
uint16_t WsClient::close_code() const { return impl_->code; }

void WsClient::close() {
  if (impl_->is_closed) return;
  beast::error_code ec;
  beast::get_lowest_layer(impl_->ws).expires_after(std::chrono::seconds(2));
  impl_->ws.close(websocket::close_code::normal, ec);
  impl_->is_closed = true;
}

void WsClient::drop_without_close() {
  beast::error_code ec;
  beast::get_lowest_layer(impl_->ws).socket().shutdown(tcp::socket::shutdown_both, ec);
  beast::get_lowest_layer(impl_->ws).socket().close(ec);
  impl_->is_closed = true;
}

}  // namespace embody::test
