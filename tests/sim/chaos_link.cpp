#include "chaos_link.hpp"

#include <boost/asio/write.hpp>
#include <algorithm>

#include "ws_client_framing.hpp"

namespace embody::sim::chaos {

namespace {
constexpr auto kWriteTimeout = std::chrono::seconds(5);
constexpr auto kHandshakeTimeout = std::chrono::seconds(5);
}  // namespace

std::vector<uint8_t> client_frame(uint8_t opcode, std::span<const uint8_t> payload, uint32_t key, bool masked) {
  std::vector<uint8_t> f(ws::kMaxFrameHeader + payload.size());
  const size_t h = ws::write_frame_header(f.data(), opcode, payload.size(), key, masked);
  std::copy(payload.begin(), payload.end(), f.begin() + static_cast<std::ptrdiff_t>(h));
  if (masked) ws::mask_payload(f.data() + h, payload.size(), key);
  f.resize(h + payload.size());
  return f;
}

Link::Link(net::any_io_executor ex) : ws_(ex), watchdog_(ex) {
  websocket::stream_base::timeout t;
  t.handshake_timeout = kHandshakeTimeout;  // also bounds the close handshake
  t.idle_timeout = websocket::stream_base::none();
  t.keep_alive_pings = false;
  ws_.set_option(t);
  ws_.read_message_max(1 << 20);
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::request_type& req) { req.set(beast::http::field::user_agent, "embody-sim-chaos"); }));
}

net::awaitable<bool> Link::connect(const WsUrl& url, int receive_buffer) {
  tcp::resolver resolver(ws_.get_executor());
  const std::string port = std::to_string(url.port);  // named: no temporaries in a co_await (GCC 12)
  auto [rec, endpoints] = co_await resolver.async_resolve(url.host, port, kTuple);
  if (rec || endpoints.empty()) {
    error_ = rec;
    co_return false;
  }
  const tcp::endpoint ep = *endpoints.begin();
  beast::error_code ec;
  if (receive_buffer > 0) {
    socket().open(ep.protocol(), ec);
    if (!ec) socket().set_option(net::socket_base::receive_buffer_size(receive_buffer), ec);
  }
  beast::get_lowest_layer(ws_).expires_after(kHandshakeTimeout);
  auto [cec] = co_await beast::get_lowest_layer(ws_).async_connect(ep, kTuple);
  beast::get_lowest_layer(ws_).expires_never();  // from here on the WebSocket's own timeouts
  error_ = cec;
  if (!cec) socket().set_option(tcp::no_delay(true), ec);
  co_return !cec;
}

net::awaitable<bool> Link::upgrade(const WsUrl& url) {
  const std::string host = url.host + ":" + std::to_string(url.port);
  auto [ec] = co_await ws_.async_handshake(host, url.target, kTuple);
  error_ = ec;
  upgraded_ = !ec;
  co_return !ec;
}

void Link::arm_watchdog() {
  watchdog_.expires_after(kWriteTimeout);
  watchdog_.async_wait([this](beast::error_code ec) {
    if (ec) return;
    beast::error_code ignored;
    socket().cancel(ignored);  // a write the server does not take for 5 s: the link is broken
  });
}

net::awaitable<bool> Link::guarded_write(std::span<const uint8_t> bytes, bool text) {
  ws_.text(text);
  arm_watchdog();
  auto [ec, n] = co_await ws_.async_write(net::buffer(bytes.data(), bytes.size()), kTuple);
  watchdog_.cancel();
  if (ec) error_ = ec;
  co_return !ec;
}

net::awaitable<bool> Link::send_text(std::string_view text) {
  co_return co_await guarded_write({reinterpret_cast<const uint8_t*>(text.data()), text.size()}, true);
}

net::awaitable<bool> Link::send_binary(std::span<const uint8_t> bytes) {
  co_return co_await guarded_write(bytes, false);
}

net::awaitable<bool> Link::write_raw(std::span<const uint8_t> bytes) {
  arm_watchdog();
  auto [ec, n] = co_await net::async_write(socket(), net::buffer(bytes.data(), bytes.size()), kTuple);
  watchdog_.cancel();
  if (ec) error_ = ec;
  co_return !ec;
}

net::awaitable<bool> Link::read() {
  consume();
  auto [ec, n] = co_await ws_.async_read(buffer_, kTuple);
  if (!ec) co_return true;
  error_ = ec;
  if (ec == websocket::error::closed) {
    close_code_ = static_cast<uint16_t>(ws_.reason().code);
    close_reason_ = std::string(ws_.reason().reason.c_str());
  }
  co_return false;
}

std::span<const uint8_t> Link::message() const {
  const auto d = buffer_.cdata();
  return {static_cast<const uint8_t*>(d.data()), d.size()};
}

net::awaitable<void> Link::close_handshake(uint16_t code) {
  if (!ws_.is_open()) co_return;
  const websocket::close_reason reason(code);
  auto [ec] = co_await ws_.async_close(reason, kTuple);
  if (ec) close_fin();
}

void Link::close_fin() {
  beast::error_code ignored;
  socket().shutdown(tcp::socket::shutdown_both, ignored);
  socket().close(ignored);
}

void Link::close_rst() {
  beast::error_code ignored;
  socket().set_option(net::socket_base::linger(true, 0), ignored);
  socket().close(ignored);
}

}  // namespace embody::sim::chaos
