// echo_floor: the load benchmark's floor. A bare Boost.Beast WebSocket server that answers
// every binary message with one binary message of --reply-bytes (the size of a room's
// snapshot), carrying the request's first 8 bytes back (kind 2, then the pose's flags, seq and
// time) so that embody-sim --echo can measure the round trip. Nothing else: no rooms, no IK, no
// tick. GET /metrics reports process CPU and memory under the server's names.
//
//   echo_floor [--host 127.0.0.1] [--port 0] [--port-file F] [--threads 2] [--reply-bytes 3208]
#include <embody/os/process_stats.hpp>
#include <sys/resource.h>
#include <unistd.h>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

namespace {

constexpr auto kTuple = net::as_tuple(net::use_awaitable);

struct Options {
  std::string host = "127.0.0.1";
  unsigned short port = 0;
  std::string port_file;
  unsigned threads = 2;
  size_t reply_bytes = 3208;  // 8 + 25 x 128: a 25-user room of 21-bone avatars
};

std::atomic<long> g_connections{0};
std::atomic<unsigned long long> g_frames_in{0}, g_frames_out{0};

double cpu_seconds() { return embody::process_cpu_seconds(); }

double rss_bytes() { return static_cast<double>(embody::process_resident_bytes()); }

std::string metrics_text() {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "process_cpu_seconds_total %.6f\nprocess_resident_memory_bytes %.0f\nembody_connections %ld\n"
                "embody_frames_in_total %llu\nembody_frames_out_total %llu\n",
                cpu_seconds(), rss_bytes(), g_connections.load(), g_frames_in.load(), g_frames_out.load());
  return buf;
}

net::awaitable<void> echo(websocket::stream<beast::tcp_stream> ws, http::request<http::string_body> req,
                          size_t reply_bytes) {
  ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws.auto_fragment(false);
  auto [aec] = co_await ws.async_accept(req, kTuple);
  if (aec) co_return;
  ++g_connections;
  beast::flat_buffer buffer;
  std::vector<uint8_t> reply(std::max<size_t>(reply_bytes, 8), 0);
  ws.binary(true);
  for (;;) {
    buffer.clear();
    auto [rec, n] = co_await ws.async_read(buffer, kTuple);
    if (rec) break;
    ++g_frames_in;
    if (!ws.got_binary() || n == 0) continue;
    const auto* p = static_cast<const uint8_t*>(buffer.cdata().data());
    reply[0] = 2;
    std::memcpy(reply.data() + 1, p + 1, std::min<size_t>(n, 8) - 1);
    auto [wec, m] = co_await ws.async_write(net::buffer(reply), kTuple);
    if (wec) break;
    ++g_frames_out;
  }
  --g_connections;
}

// One HTTP connection: /metrics, or the WebSocket upgrade (handed to echo()).
net::awaitable<void> serve(tcp::socket socket, size_t reply_bytes) {
  socket.set_option(tcp::no_delay(true));
  beast::tcp_stream stream(std::move(socket));
  beast::flat_buffer buffer;
  for (;;) {
    http::request<http::string_body> req;
    stream.expires_after(std::chrono::seconds(30));
    auto [ec, n] = co_await http::async_read(stream, buffer, req, kTuple);
    if (ec) co_return;
    if (websocket::is_upgrade(req)) {
      stream.expires_never();
      co_await echo(websocket::stream<beast::tcp_stream>(std::move(stream)), std::move(req), reply_bytes);
      co_return;
    }
    http::response<http::string_body> res{req.target() == "/metrics" ? http::status::ok : http::status::not_found,
                                          req.version()};
    res.set(http::field::content_type, "text/plain; version=0.0.4");
    res.body() = req.target() == "/metrics" ? metrics_text() : "not found\n";
    res.keep_alive(req.keep_alive());
    res.prepare_payload();
    auto [wec, m] = co_await http::async_write(stream, res, kTuple);
    if (wec || !req.keep_alive()) co_return;
  }
}

net::awaitable<void> listen(tcp::acceptor& acceptor, net::io_context& ioc, size_t reply_bytes) {
  for (;;) {
    auto [ec, socket] = co_await acceptor.async_accept(net::make_strand(ioc), kTuple);
    if (ec) {
      if (ec == net::error::operation_aborted) co_return;
      continue;  // EMFILE and friends: keep accepting
    }
    auto ex = socket.get_executor();
    net::co_spawn(ex, serve(tcp::socket(std::move(socket)), reply_bytes), [](std::exception_ptr e) {
      if (!e) return;
      try {
        std::rethrow_exception(e);
      } catch (const std::exception& x) {
        std::fprintf(stderr, "echo_floor: connection: %s\n", x.what());
      }
    });
  }
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "echo_floor: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--host") o.host = next();
    else if (a == "--port") o.port = static_cast<unsigned short>(std::stoi(next()));
    else if (a == "--port-file") o.port_file = next();
    else if (a == "--threads") o.threads = static_cast<unsigned>(std::max(1, std::stoi(next())));
    else if (a == "--reply-bytes") o.reply_bytes = std::stoul(next());
    else {
      std::fprintf(stderr, "usage: echo_floor [--host H] [--port P] [--port-file F] [--threads N] [--reply-bytes B]\n");
      return a == "--help" ? 0 : 2;
    }
  }
  net::io_context ioc(static_cast<int>(o.threads));
  tcp::acceptor acceptor(ioc, tcp::endpoint(net::ip::make_address(o.host), o.port));
  acceptor.listen(net::socket_base::max_listen_connections);
  if (!o.port_file.empty()) {
    const std::string tmp = o.port_file + ".tmp";
    if (FILE* f = std::fopen(tmp.c_str(), "w")) {
      std::fprintf(f, "%u\n", acceptor.local_endpoint().port());
      std::fclose(f);
      std::rename(tmp.c_str(), o.port_file.c_str());
    }
  }
  std::fprintf(stderr, "echo_floor listening on %s:%u (%u threads, %zu-byte replies)\n", o.host.c_str(),
               acceptor.local_endpoint().port(), o.threads, o.reply_bytes);
  net::signal_set signals(ioc, SIGINT, SIGTERM);
  signals.async_wait([&](beast::error_code, int) { ioc.stop(); });
  net::co_spawn(ioc, listen(acceptor, ioc, o.reply_bytes), net::detached);
  std::vector<std::thread> threads;
  for (unsigned t = 1; t < o.threads; ++t) threads.emplace_back([&] { ioc.run(); });
  ioc.run();
  for (auto& t : threads) t.join();
  return 0;
}
