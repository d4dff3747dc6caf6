#include "ws_test_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <variant>

namespace embody::test {

namespace net = boost::asio;
namespace ssl = net::ssl;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

namespace {

using PlainWs = websocket::stream<beast::tcp_stream>;
using TlsWs = websocket::stream<beast::ssl_stream<beast::tcp_stream>>;

constexpr const char* kTlsHost = "localhost";  // the name the test certificate carries

tcp::endpoint loopback(uint16_t port) { return {net::ip::make_address("127.0.0.1"), port}; }

// A client context that trusts `ca_file` alone: a server with any other certificate fails.
std::unique_ptr<ssl::context> client_context(const std::string& ca_file) {
  auto ctx = std::make_unique<ssl::context>(ssl::context::tls_client);
  ctx->set_verify_mode(ssl::verify_peer);
  ctx->load_verify_file(ca_file);
  return ctx;
}

// TCP connect, then a verified TLS handshake naming kTlsHost (SNI and the certificate check).
void tls_connect(beast::ssl_stream<beast::tcp_stream>& s, uint16_t port) {
  auto& tcp_stream = beast::get_lowest_layer(s);
  tcp_stream.expires_after(std::chrono::seconds(5));
  tcp_stream.connect(loopback(port));
  tcp_stream.socket().set_option(tcp::no_delay(true));
  if (!SSL_set_tlsext_host_name(s.native_handle(), kTlsHost)) throw std::runtime_error("SNI not set");
  s.set_verify_callback(ssl::host_name_verification(kTlsHost));
  s.handshake(ssl::stream_base::client);
}

template <class Stream>
HttpResult get(Stream& stream, const std::string& host, const std::string& target, const std::string& origin) {
  beast::http::request<beast::http::empty_body> req{beast::http::verb::get, target, 11};
  req.set(beast::http::field::host, host);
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
  return out;
}

}  // namespace

HttpResult http_get(uint16_t port, const std::string& target, const std::string& origin) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.expires_after(std::chrono::seconds(5));
  stream.connect(loopback(port));
  HttpResult out = get(stream, "127.0.0.1", target, origin);
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  return out;
}

HttpResult http_post(uint16_t port, const HttpPost& post) {
  namespace http = beast::http;
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.expires_after(post.timeout);
  stream.connect(loopback(port));
  http::request<http::string_body> req{http::verb::post, post.target, 11};
  req.set(http::field::host, "127.0.0.1");
  if (!post.content_type.empty()) req.set(http::field::content_type, post.content_type);
  for (const auto& [k, v] : post.headers) req.set(k, v);
  // The server may answer (413, 415, 429...) from the header and stop reading: a write that fails
  // then is not the answer; the response that came before the failure is (as curl reads it).
  beast::error_code send_ec;
  if (!post.chunked) {
    req.body() = post.body;
    req.prepare_payload();
    http::write(stream, req, send_ec);
  } else {
    req.chunked(true);
    http::request_serializer<http::string_body> sr{req};
    http::write_header(stream, sr);
    for (size_t at = 0; at < post.body.size() && !send_ec; at += 65536) {
      const std::string_view piece = std::string_view(post.body).substr(at, 65536);
      net::write(stream, http::make_chunk(net::const_buffer(piece.data(), piece.size())), send_ec);
    }
    if (!send_ec) net::write(stream, http::make_chunk_last(), send_ec);
  }
  beast::flat_buffer buffer;
  std::optional<http::response_parser<http::string_body>> parser;
  do {  // an interim 100 Continue (the request said Expect: 100-continue) comes before the answer
    parser.emplace();
    parser->body_limit(64 << 20);
    http::read(stream, buffer, *parser);
  } while (parser->get().result() == http::status::continue_);
  auto res = parser->release();
  HttpResult out;
  out.status = static_cast<int>(res.result_int());
  out.content_type = std::string(res[http::field::content_type]);
  out.body = std::move(res.body());
  if (send_ec) out.send_error = send_ec.message();
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  return out;
}

HttpResult https_get(uint16_t port, const std::string& target, const std::string& ca_file) {
  net::io_context ioc;
  auto ctx = client_context(ca_file);
  beast::ssl_stream<beast::tcp_stream> stream(ioc, *ctx);
  tls_connect(stream, port);
  HttpResult out = get(stream, kTlsHost, target, "");
  // No close_notify: a blocking TLS shutdown would wait on the server, and a test helper must not.
  beast::error_code ec;
  beast::get_lowest_layer(stream).socket().close(ec);
  return out;
}

struct WsClient::Impl {
  net::io_context ioc;
  std::unique_ptr<ssl::context> tls;  // declared before ws: a TLS stream refers to it
  std::variant<PlainWs, TlsWs> ws{std::in_place_type<PlainWs>, ioc};
  beast::flat_buffer buffer;
  bool is_closed = false;
  uint16_t code = 0;

  // Runs `f` on whichever stream this client was connected with.
  template <class F>
  decltype(auto) with(F&& f) {
    return std::visit(std::forward<F>(f), ws);
  }
};

WsClient::WsClient() : impl_(std::make_unique<Impl>()) {}
WsClient::~WsClient() = default;
WsClient::WsClient(WsClient&&) noexcept = default;
WsClient& WsClient::operator=(WsClient&&) noexcept = default;

void WsClient::connect(uint16_t port, const std::string& target, const std::string& origin) {
  auto& ws = std::get<PlainWs>(impl_->ws);
  auto& s = beast::get_lowest_layer(ws);
  s.expires_after(std::chrono::seconds(5));
  s.connect(loopback(port));
  s.socket().set_option(tcp::no_delay(true));
  if (!origin.empty())
    ws.set_option(websocket::stream_base::decorator(
        [origin](websocket::request_type& req) { req.set(beast::http::field::origin, origin); }));
  ws.handshake("127.0.0.1:" + std::to_string(port), target);
  s.expires_never();
  ws.read_message_max(16 << 20);
}

void WsClient::connect_from(const std::string& from, uint16_t port, const std::string& target) {
  auto& ws = std::get<PlainWs>(impl_->ws);
  auto& s = beast::get_lowest_layer(ws);
  s.socket().open(tcp::v4());
  s.socket().bind(tcp::endpoint(net::ip::make_address(from), 0));
  s.expires_after(std::chrono::seconds(5));
  s.connect(loopback(port));
  s.socket().set_option(tcp::no_delay(true));
  ws.handshake("127.0.0.1:" + std::to_string(port), target);
  s.expires_never();
  ws.read_message_max(16 << 20);
}

void WsClient::connect_tls(uint16_t port, const std::string& ca_file, const std::string& target) {
  impl_->tls = client_context(ca_file);
  auto& ws = impl_->ws.emplace<TlsWs>(impl_->ioc, *impl_->tls);
  tls_connect(ws.next_layer(), port);
  ws.handshake(std::string(kTlsHost) + ":" + std::to_string(port), target);
  beast::get_lowest_layer(ws).expires_never();
  ws.read_message_max(16 << 20);
}

void WsClient::send_text(const std::string& text) {
  impl_->with([&](auto& ws) {
    ws.text(true);
    ws.write(net::buffer(text));
  });
}

void WsClient::send_binary(std::span<const uint8_t> bytes) {
  impl_->with([&](auto& ws) {
    ws.binary(true);
    ws.write(net::buffer(bytes.data(), bytes.size()));
  });
}

std::optional<WsMessage> WsClient::read(std::chrono::milliseconds timeout) {
  if (impl_->is_closed) return std::nullopt;
  std::optional<WsMessage> out;
  bool done = false;
  impl_->buffer.clear();
  impl_->with([&](auto& ws) {
    ws.async_read(impl_->buffer, [&](beast::error_code ec, size_t) {
      done = true;
      if (ec) {
        impl_->is_closed = true;
        impl_->code = static_cast<uint16_t>(ws.reason().code);
        return;
      }
      WsMessage m;
      m.binary = ws.got_binary();
      m.data = beast::buffers_to_string(impl_->buffer.data());
      out = std::move(m);
    });
  });
  impl_->ioc.restart();
  impl_->ioc.run_for(timeout);
  if (!done) {
    // Abandon the read: cancel it and let the handler run. Beast marks the stream failed on the
    // cancel, so a later write throws "Operation canceled": wait long enough for what must come.
    impl_->with([](auto& ws) { beast::get_lowest_layer(ws).cancel(); });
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
  impl_->with([](auto& ws) {
    beast::error_code ec;
    beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(2));
    ws.close(websocket::close_code::normal, ec);
  });
  impl_->is_closed = true;
}

void WsClient::drop_without_close() {
  impl_->with([](auto& ws) {
    beast::error_code ec;
    beast::get_lowest_layer(ws).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws).socket().close(ec);
  });
  impl_->is_closed = true;
}

}  // namespace embody::test
