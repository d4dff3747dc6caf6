// The simulator's own WebSocket client framing (ws_client_framing.hpp) against Beast on loopback:
// a Beast websocket::stream server accepts the module's handshake, reads the frames it writes
// (text, binary, ping, close; payloads around the 7-bit, 16-bit and 64-bit length boundaries),
// and the module parses what Beast writes (the same, plus pings, fragments and a close).
#include "ws_client_framing.hpp"

#include <gtest/gtest.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core/buffers_to_string.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <functional>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace embody::sim::ws {
namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

const std::vector<size_t> kSizes = {0, 1, 125, 126, 127, 65535, 65536, 200000};

// Text must be UTF-8 (Beast checks); binary gets every byte value.
std::vector<uint8_t> payload(uint8_t opcode, size_t n) {
  std::vector<uint8_t> p(n);
  for (size_t i = 0; i < n; ++i)
    p[i] = opcode == op_text ? static_cast<uint8_t>('a' + i % 26) : static_cast<uint8_t>(i * 31 + 7);
  return p;
}

std::string_view as_text(std::span<const uint8_t> p) { return {reinterpret_cast<const char*>(p.data()), p.size()}; }

// The client's side of a loopback connection: the module's handshake and framing on a plain socket.
class Client {
 public:
  Client(net::io_context& ioc, const tcp::endpoint& server) : socket_(ioc) { socket_.connect(server); }

  // RFC 6455 4.1 with the module's key; true when the server's accept is the one the module expects.
  bool handshake() {
    const HandshakeKey key = make_handshake_key();
    http::request<http::empty_body> req{http::verb::get, "/ws", 11};
    req.set(http::field::host, "127.0.0.1");
    req.set(http::field::upgrade, "websocket");
    req.set(http::field::connection, "Upgrade");
    req.set(http::field::sec_websocket_key, view(key));
    req.set(http::field::sec_websocket_version, "13");
    http::write(socket_, req);
    beast::flat_buffer buffer;
    http::response_parser<http::empty_body> parser;
    http::read(socket_, buffer, parser);
    const auto rest = buffer.cdata();
    const auto* p = static_cast<const uint8_t*>(rest.data());
    in_.assign(p, p + rest.size());
    const auto got = parser.get()[http::field::sec_websocket_accept];
    return parser.get().result() == http::status::switching_protocols &&
           std::string_view(got.data(), got.size()) == view(accept_for(view(key)));
  }

  void send(uint8_t opcode, std::span<const uint8_t> body, uint32_t key = 0x12345678) {
    std::vector<uint8_t> frame(kMaxFrameHeader + body.size());
    const size_t n = encode_frame(frame.data(), opcode, body, key);
    net::write(socket_, net::buffer(frame.data(), n));
  }

  // After the close handshake: Beast, as the server, drains the socket until our EOF.
  void shutdown_send() { socket_.shutdown(tcp::socket::shutdown_send); }

  // The next whole frame (its payload copied out); false at EOF.
  bool next(uint8_t& opcode, bool& fin, std::vector<uint8_t>& body) {
    for (;;) {
      Frame f;
      const ParsedFrame r = parse_server_frame(in_, 1 << 20, f);
      EXPECT_NE(r.status, ParsedFrame::bad) << describe(r);
      if (r.status == ParsedFrame::bad) return false;
      if (r.status == ParsedFrame::frame) {
        opcode = f.opcode;
        fin = f.fin;
        body.assign(f.payload.begin(), f.payload.end());
        in_.erase(in_.begin(), in_.begin() + static_cast<std::ptrdiff_t>(r.used));
        return true;
      }
      if (r.needed) {
        EXPECT_GT(r.needed, in_.size());
      }
      uint8_t chunk[4096];  // small reads: the parser sees frames cut at many places
      boost::system::error_code ec;
      const size_t n = socket_.read_some(net::buffer(chunk), ec);
      if (ec) return false;
      in_.insert(in_.end(), chunk, chunk + n);
    }
  }

 private:
  tcp::socket socket_;
  std::vector<uint8_t> in_;
};

// A Beast server on an ephemeral loopback port, running `body` on the one connection it accepts.
class BeastServer {
 public:
  explicit BeastServer(std::function<void(websocket::stream<tcp::socket>&)> body)
      : acceptor_(ioc_, {net::ip::address_v4::loopback(), 0}) {
    thread_ = std::thread([this, body = std::move(body)] {
      try {
        websocket::stream<tcp::socket> ws(acceptor_.accept());
        ws.accept();
        body(ws);
      } catch (const std::exception& e) {
        error_ = e.what();
      }
    });
  }
  ~BeastServer() {
    if (thread_.joinable()) thread_.join();
  }
  net::io_context& ioc() { return ioc_; }
  tcp::endpoint endpoint() const { return acceptor_.local_endpoint(); }
  // Waits for the server's side to end; its exception, if any.
  std::string finish() {
    thread_.join();
    return error_;
  }

 private:
  net::io_context ioc_;
  tcp::acceptor acceptor_;
  std::thread thread_;
  std::string error_;
};

TEST(SimWsFraming, AcceptIsTheRfcExamplesAnswer) {
  EXPECT_EQ(view(accept_for("dGhlIHNhbXBsZSBub25jZQ==")), "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=");  // RFC 6455 1.3
}

TEST(SimWsFraming, KeysAreBase64Of16FreshBytes) {
  std::set<std::string> seen;
  for (int i = 0; i < 100; ++i) {
    const HandshakeKey k = make_handshake_key();
    EXPECT_EQ(view(k).substr(22), "==");  // 16 bytes: 22 characters and padding
    EXPECT_EQ(view(k).find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/="),
              std::string_view::npos);
    seen.insert(std::string(view(k)));
  }
  EXPECT_EQ(seen.size(), 100u);
}

TEST(SimWsFraming, HeaderTakesTheShortestLengthForm) {
  uint8_t h[kMaxFrameHeader];
  for (auto [size, length_bytes] : std::vector<std::pair<size_t, size_t>>{
           {0, 0}, {125, 0}, {126, 2}, {65535, 2}, {65536, 8}, {200000, 8}}) {
    SCOPED_TRACE(size);
    EXPECT_EQ(write_frame_header(h, op_binary, size, 1), 2 + length_bytes + 4);
    EXPECT_EQ(h[0], 0x80 | op_binary);
    EXPECT_EQ(h[1] & 0x80, 0x80);
    EXPECT_EQ(write_frame_header(h, op_text, size, 1, false), 2 + length_bytes);
    EXPECT_EQ(h[1] & 0x80, 0);
  }
}

TEST(SimWsFraming, RefusesRsvBitsMaskedAndOversizedFrames) {
  Frame f;
  const uint8_t rsv[] = {0x80 | 0x40 | op_text, 0};
  EXPECT_EQ(parse_server_frame(rsv, 100, f).fault, FrameFault::rsv_bits);
  uint8_t masked[kMaxFrameHeader];
  const size_t n = write_frame_header(masked, op_text, 0, 7);
  EXPECT_EQ(parse_server_frame({masked, n}, 100, f).fault, FrameFault::masked);
  uint8_t big[kMaxFrameHeader];
  const size_t m = write_frame_header(big, op_binary, 101, 0, false);
  const ParsedFrame r = parse_server_frame({big, m}, 100, f);
  EXPECT_EQ(r.status, ParsedFrame::bad);
  EXPECT_EQ(r.fault, FrameFault::too_large);
  EXPECT_EQ(describe(r), "frame of 101 bytes");
  // Incomplete: nothing known, then the whole frame's size once the header is in.
  EXPECT_EQ(parse_server_frame({big, 1}, 1000, f).status, ParsedFrame::incomplete);
  EXPECT_EQ(parse_server_frame({big, 1}, 1000, f).needed, 0u);
  EXPECT_EQ(parse_server_frame({big, m}, 1000, f).needed, m + 101);
}

TEST(SimWsFraming, BeastReadsTheFramesTheModuleWrites) {
  struct Got {
    bool text;
    std::string bytes;
  };
  std::vector<Got> got;
  std::vector<std::string> pings;
  uint16_t close_code = 0;
  BeastServer server([&](websocket::stream<tcp::socket>& ws) {
    ws.read_message_max(1 << 20);
    ws.control_callback([&](websocket::frame_type kind, beast::string_view p) {
      if (kind == websocket::frame_type::ping) pings.emplace_back(p);
    });
    for (;;) {
      beast::flat_buffer b;
      boost::system::error_code ec;
      ws.read(b, ec);
      if (ec == websocket::error::closed) break;
      if (ec) throw boost::system::system_error(ec);
      got.push_back({ws.got_text(), beast::buffers_to_string(b.cdata())});
    }
    close_code = static_cast<uint16_t>(ws.reason().code);
  });
  Client client(server.ioc(), server.endpoint());
  ASSERT_TRUE(client.handshake());
  uint32_t key = 0x01020304;
  for (size_t n : kSizes)
    for (uint8_t op : {op_text, op_binary}) client.send(op, payload(op, n), key = key * 2654435761u + 1);
  const std::string ping = "are you there";
  client.send(op_ping, {reinterpret_cast<const uint8_t*>(ping.data()), ping.size()});
  const uint8_t close[2] = {1000 >> 8, 1000 & 0xff};
  client.send(op_close, close);
  // Beast answers the ping with a pong and the close with its own close, then ends the stream.
  uint8_t opcode = 0;
  bool fin = false;
  std::vector<uint8_t> body;
  ASSERT_TRUE(client.next(opcode, fin, body));
  EXPECT_EQ(opcode, op_pong);
  EXPECT_EQ(as_text(body), ping);
  ASSERT_TRUE(client.next(opcode, fin, body));
  EXPECT_EQ(opcode, op_close);
  ASSERT_EQ(body.size(), 2u);
  EXPECT_EQ(body[0] << 8 | body[1], 1000);
  client.shutdown_send();
  EXPECT_FALSE(client.next(opcode, fin, body));  // EOF
  ASSERT_EQ(server.finish(), "");

  ASSERT_EQ(got.size(), 2 * kSizes.size());
  for (size_t i = 0; i < got.size(); ++i) {
    const uint8_t op = i % 2 == 0 ? op_text : op_binary;
    const auto want = payload(op, kSizes[i / 2]);
    SCOPED_TRACE("message " + std::to_string(i));
    EXPECT_EQ(got[i].text, op == op_text);
    EXPECT_EQ(got[i].bytes, as_text(want));
  }
  EXPECT_EQ(pings, std::vector<std::string>{ping});
  EXPECT_EQ(close_code, 1000);
}

TEST(SimWsFraming, ModuleParsesTheFramesBeastWrites) {
  const std::string fragmented(10000, 'f');
  BeastServer server([&](websocket::stream<tcp::socket>& ws) {
    ws.auto_fragment(false);
    for (size_t n : kSizes)
      for (uint8_t op : {op_text, op_binary}) {
        const auto p = payload(op, n);
        ws.text(op == op_text);
        ws.write(net::buffer(p));
      }
    ws.ping("ping payload");
    ws.auto_fragment(true);  // Beast splits a message into write_buffer_bytes pieces
    ws.write_buffer_bytes(1024);
    ws.text(true);
    ws.write(net::buffer(fragmented));
    ws.close(websocket::close_reason(websocket::close_code::going_away, "bye"));  // 1001  // waits for the client's close
  });
  Client client(server.ioc(), server.endpoint());
  ASSERT_TRUE(client.handshake());
  uint8_t opcode = 0;
  bool fin = false;
  std::vector<uint8_t> body;
  for (size_t n : kSizes)
    for (uint8_t op : {op_text, op_binary}) {
      SCOPED_TRACE(std::to_string(op) + " " + std::to_string(n));
      ASSERT_TRUE(client.next(opcode, fin, body));
      EXPECT_EQ(opcode, op);
      EXPECT_TRUE(fin);
      EXPECT_EQ(body, payload(op, n));
    }
  ASSERT_TRUE(client.next(opcode, fin, body));
  EXPECT_EQ(opcode, op_ping);
  EXPECT_EQ(as_text(body), "ping payload");
  // The fragments: a text frame without FIN, continuations, the last with FIN.
  std::string message;
  size_t frames = 0;
  do {
    ASSERT_TRUE(client.next(opcode, fin, body));
    EXPECT_EQ(opcode, frames == 0 ? op_text : op_continuation);
    message += as_text(body);
    ++frames;
  } while (!fin);
  EXPECT_GT(frames, 1u);
  EXPECT_EQ(message, fragmented);
  ASSERT_TRUE(client.next(opcode, fin, body));
  EXPECT_EQ(opcode, op_close);
  ASSERT_GE(body.size(), 2u);
  EXPECT_EQ(body[0] << 8 | body[1], 1001);
  EXPECT_EQ(as_text(std::span(body).subspan(2)), "bye");
  client.send(op_close, std::span(body).first(2));
  client.shutdown_send();
  EXPECT_EQ(server.finish(), "");
}

}  // namespace
}  // namespace embody::sim::ws
