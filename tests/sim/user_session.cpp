// A simulated user's life: its ramp slot, then connections (TCP, the WebSocket upgrade, hello,
// every frame read until the stream closes) for as long as the server redirects it.
#include "user_session.hpp"

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/connect.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>
#include <cstring>

#include <embody/protocol/message_json.hpp>
#include "shard_impl.hpp"

namespace embody::sim {

namespace net = boost::asio;
namespace http = boost::beast::http;
using tcp = net::ip::tcp;
using error_code = boost::system::error_code;

namespace {

constexpr int kMaxRedirects = 3;
constexpr size_t kMaxMessage = 1 << 20;  // larger frames from the server are an error

// Why a connection ended, for the problem log.
std::string end_cause(const Link& l, const error_code& ec) {
  return (l.timed_out ? std::string("timed out") : ec.message()) + " (close " + std::to_string(l.close_code) +
         " " + l.close_reason + ")";
}

}  // namespace

Shard::Impl::Impl(SimShared& shared, net::io_context& context)
    : sh(shared),
      ioc(context),
      pacer_timer(context),
      period(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / shared.options.rate))) {}

void Shard::Impl::flush() {
  auto add = [](std::atomic<uint64_t>& to, uint64_t& from) {
    if (from) to.fetch_add(from, std::memory_order_relaxed);
    from = 0;
  };
  add(sh.counters.snapshots, snapshots);
  add(sh.counters.bytes_in, bytes_in);
  add(sh.counters.poses, poses);
  add(sh.counters.bytes_out, bytes_out);
  add(sh.counters.voice_sent, voice_sent);
  add(sh.counters.voice_heard, voice_heard);
  add(sh.counters.voice_heard_bytes, voice_heard_bytes);
}

void Shard::Impl::fail_connect(const SimUser& u, const std::string& what) {
  sh.counters.connect_failures.fetch_add(1);
  sh.problems.add(who(u) + ": " + what);
}

net::awaitable<void> Shard::Impl::run_user(SimUser& u) {
  // The ramp: user i connects at i / users of the ramp.
  net::steady_timer start(ioc);
  const double at = sh.options.ramp * static_cast<double>(u.index) / static_cast<double>(sh.options.users);
  start.expires_at(sh.t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(at)));
  (void)co_await start.async_wait(kTuple);
  WsUrl url = sh.options.url;
  for (int hop = 0; hop <= kMaxRedirects && !sh.stopping; ++hop) {
    auto next = co_await run_connection(u, url);
    if (!next) break;
    sh.counters.redirects.fetch_add(1);
    url = *next;
  }
  flush();
}

// One connection; returns where the server redirected the user, if it did and the close was clean.
net::awaitable<std::optional<WsUrl>> Shard::Impl::run_connection(SimUser& u, const WsUrl& url) {
  auto l = std::make_shared<Link>(ioc, u.index);
  if (!co_await open_socket(l, u, url)) co_return std::nullopt;
  if (!co_await upgrade(l, u, url)) co_return std::nullopt;
  if (sh.options.mode == SimMode::echo) {
    on_welcomed(l, u);  // the floor has no hello: the user sends at once
  } else {
    if (!say_hello(l, u)) co_return std::nullopt;
    arm_watchdog(l, kConnectTimeout);  // for the welcome, which the read loop finds
  }
  const error_code ec = co_await read_until_closed(l, u);
  co_return account_for_end(l, u, ec);
}

// TCP, within kConnectTimeout (the watchdog stays armed through the upgrade).
net::awaitable<bool> Shard::Impl::open_socket(const LinkPtr& l, const SimUser& u, const WsUrl& url) {
  tcp::resolver resolver(ioc);
  auto [rec, endpoints] = co_await resolver.async_resolve(url.host, std::to_string(url.port), kTuple);
  if (rec) {
    fail_connect(u, "resolve " + url.host + ": " + rec.message());
    co_return false;
  }
  arm_watchdog(l, kConnectTimeout);
  auto [cec, ep] = co_await net::async_connect(l->socket, endpoints, kTuple);
  if (cec) {
    l->watchdog.cancel();
    fail_connect(u, "connect " + url.text() + ": " + cec.message());
    co_return false;
  }
  l->socket.set_option(tcp::no_delay(true));
  co_return true;
}

// The WebSocket upgrade (RFC 6455 4.1), with Beast's HTTP only; the framing after it is ours.
net::awaitable<bool> Shard::Impl::upgrade(const LinkPtr& l, const SimUser& u, const WsUrl& url) {
  const ws::HandshakeKey key = ws::make_handshake_key();
  http::request<http::empty_body> req{http::verb::get, url.target, 11};
  req.set(http::field::host, url.host + ":" + std::to_string(url.port));
  req.set(http::field::upgrade, "websocket");
  req.set(http::field::connection, "Upgrade");
  req.set(http::field::sec_websocket_key, ws::view(key));
  req.set(http::field::sec_websocket_version, "13");
  req.set(http::field::user_agent, "embody-sim");
  auto [wec, wn] = co_await http::async_write(l->socket, req, kTuple);
  boost::beast::flat_buffer buffer;
  http::response_parser<http::empty_body> parser;
  error_code ec = wec;
  if (!ec) std::tie(ec, std::ignore) = co_await http::async_read(l->socket, buffer, parser, kTuple);
  if (ec) {
    l->watchdog.cancel();
    fail_connect(u, "websocket handshake: " + ec.message());
    co_return false;
  }
  const auto& res = parser.get();
  const auto got = res[http::field::sec_websocket_accept];
  if (res.result() != http::status::switching_protocols ||
      std::string_view(got.data(), got.size()) != ws::view(ws::accept_for(ws::view(key)))) {
    l->watchdog.cancel();
    fail_connect(u, "websocket handshake: HTTP " + std::to_string(res.result_int()) + " " +
                        std::string(res.reason().data(), res.reason().size()));
    co_return false;
  }
  // Bytes after the response are the first frames.
  const auto rest = buffer.cdata();
  if (rest.size() > l->in.size()) l->in.resize(rest.size());
  std::memcpy(l->in.data(), rest.data(), rest.size());
  l->in_end = rest.size();
  // From here on writes are non-blocking sends (shard_send.cpp): the shard's thread never waits.
  l->socket.non_blocking(true);
  co_return true;
}

bool Shard::Impl::say_hello(const LinkPtr& l, SimUser& u) {
  protocol::Hello hello;
  hello.name = "sim-" + std::to_string(u.index);
  hello.room = sh.options.room_prefix + std::to_string(u.room);
  hello.avatar = sh.options.avatar;
  if (sh.options.hands) hello.features = {std::string(protocol::kFeatureHands)};
  if (sh.options.talkers > 0) hello.features.emplace_back(protocol::kFeatureVoice);
  if (send_text(l, u, protocol::to_json(hello))) return true;
  l->watchdog.cancel();
  fail_connect(u, "hello: not written");
  return false;
}

void Shard::Impl::on_welcomed(const LinkPtr& l, SimUser& u) {
  l->welcomed = true;
  l->watchdog.cancel();
  u.welcomed = true;
  sh.counters.connected.fetch_add(1);
  sh.counters.ever_connected.fetch_add(1);
  if (sh.stopping.load()) say_goodbye(l, u);
  else start_sending(u, l);
}

// Reads until the stream ends (the socket's error: EOF after a clean close, or what went wrong) or
// the reader must stop (a protocol error, a refusal: no error).
net::awaitable<error_code> Shard::Impl::read_until_closed(const LinkPtr& l, SimUser& u) {
  int64_t now_ns = sh.since_t0(Clock::now());
  for (;;) {
    size_t needed = 0;
    if (!parse_buffered_frames(l, u, now_ns, needed)) co_return error_code{};
    // Keep the unparsed tail at the front; grow only for a frame larger than the buffer.
    if (l->in_begin > 0) {
      std::memmove(l->in.data(), l->in.data() + l->in_begin, l->in_end - l->in_begin);
      l->in_end -= l->in_begin;
      l->in_begin = 0;
    }
    if (needed > l->in.size()) l->in.resize(needed);
    auto [ec, n] =
        co_await l->socket.async_read_some(net::buffer(l->in.data() + l->in_end, l->in.size() - l->in_end), kTuple);
    if (ec) co_return ec;
    l->in_end += n;
    now_ns = sh.since_t0(Clock::now());  // one clock read per read: every frame in it arrived now
  }
}

// Handles every whole frame in the buffer. Returns false when the reader must stop; true when
// the rest is incomplete (`needed`: the next frame's size once its header is in, else 0).
bool Shard::Impl::parse_buffered_frames(const LinkPtr& l, SimUser& u, int64_t now_ns, size_t& needed) {
  while (!l->stop_reading) {
    ws::Frame f;
    const ws::ParsedFrame r =
        ws::parse_server_frame({l->in.data() + l->in_begin, l->in_end - l->in_begin}, kMaxMessage, f);
    if (r.status == ws::ParsedFrame::incomplete) {
      needed = r.needed;
      return true;
    }
    if (r.status == ws::ParsedFrame::bad) {
      report_error(u, ws::describe(r));
      l->stop_reading = true;
      break;
    }
    l->in_begin += r.used;
    on_frame(l, u, f, now_ns);
  }
  return false;
}

// Counts how the connection ended and returns the redirect to follow, if any.
std::optional<WsUrl> Shard::Impl::account_for_end(const LinkPtr& l, const SimUser& u, const error_code& ec) {
  l->ended = true;
  l->watchdog.cancel();
  error_code ignored;
  l->socket.close(ignored);
  if (!l->welcomed) {
    if (!l->refused && !l->redirect) fail_connect(u, "before welcome: " + end_cause(*l, ec));
    return l->refused ? std::nullopt : l->redirect;
  }
  // A clean end: we said bye (or closed for a redirect) and the server's close frame came.
  const bool expected =
      l->close_received && (l->stop == StopReason::redirect || l->stop == StopReason::run_over);
  if (!expected && sh.stopping.load()) {
    // The run was over and this user was still reading a backlog when the stream went: not a
    // disconnect of the measured run, but worth a number.
    sh.counters.unclean_stops.fetch_add(1);
  } else if (!expected) {
    sh.counters.disconnects.fetch_add(1);
    sh.problems.add(who(u) + ": disconnected: " + end_cause(*l, ec));
  }
  sh.counters.connected.fetch_sub(1);
  return expected && l->stop == StopReason::redirect ? l->redirect : std::nullopt;
}

Shard::Shard(SimShared& shared, net::io_context& ioc) : impl_(std::make_unique<Impl>(shared, ioc)) {}
Shard::~Shard() = default;

void Shard::spawn_user(SimUser& user, std::function<void(std::exception_ptr)> done) {
  net::co_spawn(impl_->ioc, impl_->run_user(user), std::move(done));
}

void Shard::spawn_pacer(std::function<void(std::exception_ptr)> done) {
  net::co_spawn(impl_->ioc, impl_->pace(), std::move(done));
}

void Shard::flush_counters() { impl_->flush(); }

}  // namespace embody::sim
