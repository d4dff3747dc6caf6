#include "user_session.hpp"

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/this_coro.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <cstring>
#include <optional>

#include "message_json.hpp"
#include "message_parse.hpp"
#include "pose_frame.hpp"

namespace embody::sim {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

namespace {

constexpr auto kTuple = net::as_tuple(net::use_awaitable);
constexpr int kMaxRedirects = 3;

enum class StopReason { none, redirect, run_over, broken };

// One WebSocket connection of a user; shared by its reader (the user coroutine) and its sender.
// Only the sender writes (poses, then bye or close), so Beast never sees two writes at once.
struct Connection {
  explicit Connection(const net::any_io_executor& ex) : ws(ex), send_timer(ex), join_timer(ex) {}
  websocket::stream<beast::tcp_stream> ws;
  beast::flat_buffer buffer;
  net::steady_timer send_timer;  // the sender's next deadline; cancelled to wake it early
  net::steady_timer join_timer;  // the reader waits on it for the sender to finish
  StopReason stop = StopReason::none;
  bool sender_done = true;
};

std::string describe(const beast::error_code& ec) { return ec.message(); }

// Latency: every pose this ack covers that was not covered before was answered now.
void on_ack(SimShared& sh, SimUser& u, uint16_t ack, int64_t now_ns) {
  if (!protocol::seq_newer(ack, u.last_acked)) return;
  const uint16_t span = static_cast<uint16_t>(ack - u.last_acked);
  if (span <= SimUser::kRing) {
    for (uint16_t s = static_cast<uint16_t>(u.last_acked + 1);; ++s) {
      int64_t& sent = u.sent_ns[s % SimUser::kRing];
      if (sent >= 0) {
        const int64_t lat = now_ns - sent;
        sh.recent.record(lat);
        if (sh.in_window(sent)) sh.latency.record(lat);
        sent = -1;
      }
      if (s == ack) break;
    }
  }
  u.last_acked = ack;
}

void count_snapshot(SimShared& sh, SimUser& u, uint32_t tick, int64_t now_ns) {
  sh.counters.snapshots.fetch_add(1, std::memory_order_relaxed);
  if (!sh.in_window(now_ns)) return;
  if (u.received == 0) {
    u.first_tick = tick;
    u.first_ns = now_ns;
  }
  ++u.received;
  u.last_tick = tick;
  u.last_ns = now_ns;
}

// A snapshot: find this user's entry (decoding once per room and distinct frame) and its ack.
void on_snapshot(SimShared& sh, SimUser& u, std::span<const uint8_t> bytes, int64_t now_ns) {
  if (sh.options.mode == SimMode::echo) {
    // The floor's reply carries the pose's header back: seq at bytes 2..3.
    if (bytes.size() < 4) {
      sh.counters.errors.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const uint16_t seq = static_cast<uint16_t>(bytes[2] | bytes[3] << 8);
    count_snapshot(sh, u, 0, now_ns);
    on_ack(sh, u, seq, now_ns);
    return;
  }
  RoomView& view = *sh.rooms[u.room];
  // The slot of this frame's tick (bytes 4..7; decode_snapshot checks the rest).
  const uint32_t raw_tick = bytes.size() >= 8 ? static_cast<uint32_t>(bytes[4] | bytes[5] << 8 | bytes[6] << 16 |
                                                                      static_cast<uint32_t>(bytes[7]) << 24)
                                              : 0;
  uint32_t tick = 0;
  std::optional<uint16_t> ack;
  {
    std::lock_guard lock(view.mutex);
    RoomView::Slot& slot = view.slots[raw_tick % RoomView::kSlots];
    const bool same = slot.valid && slot.bytes.size() == bytes.size() &&
                      std::memcmp(slot.bytes.data(), bytes.data(), bytes.size()) == 0;
    if (!same) {
      auto r = protocol::decode_snapshot(bytes, slot.snapshot);
      if (!r) {
        slot.valid = false;
        sh.counters.errors.fetch_add(1, std::memory_order_relaxed);
        sh.problems.add("snapshot: " + r.error().message);
        return;
      }
      slot.bytes.assign(bytes.begin(), bytes.end());
      slot.valid = true;
    }
    tick = slot.snapshot.tick;
    for (const auto& e : slot.snapshot.entries)
      if (e.id == u.id) {
        ack = e.ack_seq;
        break;
      }
  }
  count_snapshot(sh, u, tick, now_ns);
  if (!ack) {
    sh.counters.missing_self.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  on_ack(sh, u, *ack, now_ns);
}

// Sends pose frames at absolute deadlines (a per-user phase within the period; a missed deadline
// is skipped, not sent in a burst), then bye (end of run) or a close (redirect).
net::awaitable<void> send_loop(SimShared& sh, SimUser& u, std::shared_ptr<Connection> c) {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / sh.options.rate));
  const MotionSource& motion = *sh.motions[u.index % sh.motions.size()];
  const double phase = std::fmod(0.5 + 0.6180339887498949 * static_cast<double>(u.index), 1.0);
  auto next = Clock::now() + std::chrono::duration_cast<Clock::duration>(period * phase);
  protocol::PoseFrame pose;
  std::array<uint8_t, protocol::kPoseFrameSize> frame;
  while (c->stop == StopReason::none && !sh.stopping.load(std::memory_order_relaxed)) {
    c->send_timer.expires_at(next);
    (void)co_await c->send_timer.async_wait(kTuple);
    if (c->stop != StopReason::none || sh.stopping.load(std::memory_order_relaxed)) break;
    auto now = Clock::now();
    if (now < next) continue;  // woken early for nothing
    if (now - next >= period) {
      const auto behind = (now - next) / period;
      sh.counters.late_sends.fetch_add(static_cast<uint64_t>(behind), std::memory_order_relaxed);
      next += behind * period;
    }
    const int64_t now_ns = sh.since_t0(now);
    motion.sample(static_cast<double>(now_ns) / 1e9, u.index, pose);
    pose.seq = u.next_seq++;
    pose.client_time_ms = static_cast<uint32_t>(now_ns / 1'000'000);
    protocol::encode_pose(pose, frame);
    u.sent_ns[pose.seq % SimUser::kRing] = now_ns;
    if (sh.in_window(now_ns)) ++u.poses_in_window;
    c->ws.binary(true);
    auto [ec, n] = co_await c->ws.async_write(net::buffer(frame), kTuple);
    if (ec) {
      // Beast fails the whole stream: the pending read ends with operation_aborted, so the
      // cause is named here (a reset from the server's stall guard, for one).
      if (c->stop == StopReason::none && !sh.stopping.load())
        sh.problems.add("user " + std::to_string(u.index) + ": pose write: " + ec.message());
      if (c->stop == StopReason::none) c->stop = StopReason::broken;
      co_return;
    }
    sh.counters.bytes_out.fetch_add(n, std::memory_order_relaxed);
    sh.counters.poses.fetch_add(1, std::memory_order_relaxed);
    next += period;
  }
  if (c->stop == StopReason::broken) co_return;
  if (c->stop == StopReason::none) c->stop = StopReason::run_over;
  if (c->stop == StopReason::run_over && sh.options.mode == SimMode::embody) {
    // bye: the server removes us and closes with 1000; the reader sees that close.
    c->ws.text(true);
    const std::string bye = protocol::to_json(protocol::Bye{});
    auto [ec, n] = co_await c->ws.async_write(net::buffer(bye), kTuple);
    if (!ec) sh.counters.bytes_out.fetch_add(n, std::memory_order_relaxed);
  } else {
    (void)co_await c->ws.async_close(websocket::close_code::normal, kTuple);
  }
}

// Reads the next message into c.buffer. Returns false on a closed or broken stream.
net::awaitable<bool> read_one(SimShared& sh, Connection& c, beast::error_code& ec) {
  c.buffer.clear();
  auto [e, n] = co_await c.ws.async_read(c.buffer, kTuple);
  ec = e;
  if (e) co_return false;
  sh.counters.bytes_in.fetch_add(n, std::memory_order_relaxed);
  co_return true;
}

std::string_view text_of(const beast::flat_buffer& b) {
  return {static_cast<const char*>(b.cdata().data()), b.cdata().size()};
}

std::span<const uint8_t> bytes_of(const beast::flat_buffer& b) {
  return {static_cast<const uint8_t*>(b.cdata().data()), b.cdata().size()};
}

// One connection to `url`: handshake, hello, welcome, then read until the stream closes.
// Returns the redirect target when the server sent one.
net::awaitable<std::optional<WsUrl>> run_connection(SimShared& sh, SimUser& u, const WsUrl& url) {
  auto ex = co_await net::this_coro::executor;
  auto c = std::make_shared<Connection>(ex);
  auto& lowest = beast::get_lowest_layer(c->ws);
  const std::string who = "user " + std::to_string(u.index);

  // 1. TCP and the WebSocket upgrade, within 20 s (a loaded machine is slow to accept).
  tcp::resolver resolver(ex);
  auto [rec, endpoints] = co_await resolver.async_resolve(url.host, std::to_string(url.port), kTuple);
  if (rec) {
    sh.counters.connect_failures.fetch_add(1);
    sh.problems.add(who + ": resolve " + url.host + ": " + describe(rec));
    co_return std::nullopt;
  }
  lowest.expires_after(std::chrono::seconds(20));
  auto [cec, ep] = co_await lowest.async_connect(endpoints, kTuple);
  if (cec) {
    sh.counters.connect_failures.fetch_add(1);
    sh.problems.add(who + ": connect " + url.text() + ": " + describe(cec));
    co_return std::nullopt;
  }
  lowest.socket().set_option(tcp::no_delay(true));
  auto [hec] = co_await c->ws.async_handshake(url.host + ":" + std::to_string(url.port), url.target, kTuple);
  if (hec) {
    sh.counters.connect_failures.fetch_add(1);
    sh.problems.add(who + ": websocket handshake: " + describe(hec));
    co_return std::nullopt;
  }
  lowest.expires_never();
  c->ws.read_message_max(1 << 20);
  c->ws.auto_fragment(false);

  // 2. hello -> welcome (embody mode); a refusal or a redirect ends this connection.
  beast::error_code ec;
  std::optional<WsUrl> redirect;
  if (sh.options.mode == SimMode::embody) {
    protocol::Hello hello;
    hello.name = "sim-" + std::to_string(u.index);
    hello.room = sh.options.room_prefix + std::to_string(u.room);
    hello.avatar = sh.options.avatar;
    const std::string text = protocol::to_json(hello);
    c->ws.text(true);
    auto [wec, wn] = co_await c->ws.async_write(net::buffer(text), kTuple);
    if (wec) {
      sh.counters.connect_failures.fetch_add(1);
      sh.problems.add(who + ": hello: " + describe(wec));
      co_return std::nullopt;
    }
    sh.counters.bytes_out.fetch_add(wn, std::memory_order_relaxed);
    lowest.expires_after(std::chrono::seconds(20));
    bool welcomed = false;
    while (!welcomed) {
      if (!co_await read_one(sh, *c, ec)) {
        sh.counters.connect_failures.fetch_add(1);
        sh.problems.add(who + ": before welcome: " + describe(ec) + " (close " +
                        std::to_string(c->ws.reason().code) + " " + std::string(c->ws.reason().reason.data(), c->ws.reason().reason.size()) + ")");
        co_return std::nullopt;
      }
      if (c->ws.got_binary()) continue;  // a snapshot can only follow welcome; ignore
      sh.counters.text_in.fetch_add(1, std::memory_order_relaxed);
      auto msg = protocol::parse_server_message(text_of(c->buffer));
      if (!msg) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": server message: " + msg.error().message);
        continue;
      }
      if (auto* w = std::get_if<protocol::Welcome>(&*msg)) {
        u.id = w->id;
        sh.counters.tick_rate.store(w->tick_rate, std::memory_order_relaxed);
        welcomed = true;
      } else if (auto* e = std::get_if<protocol::ErrorMessage>(&*msg)) {
        sh.counters.errors.fetch_add(1);
        sh.counters.connect_failures.fetch_add(1);
        sh.problems.add(who + ": hello refused: " + e->code + ": " + e->message);
        if (!e->fatal) (void)co_await c->ws.async_close(websocket::close_code::normal, kTuple);
        co_return std::nullopt;
      } else if (auto* r = std::get_if<protocol::Redirect>(&*msg)) {
        std::string error;
        redirect = parse_ws_url(r->url, error);
        if (!redirect) {
          sh.counters.errors.fetch_add(1);
          sh.problems.add(who + ": redirect refused: " + error);
        }
        (void)co_await c->ws.async_close(websocket::close_code::normal, kTuple);
        co_return redirect;
      }
    }
    lowest.expires_never();
  }
  u.welcomed = true;
  sh.counters.connected.fetch_add(1);
  sh.counters.ever_connected.fetch_add(1);

  // 3. The sender runs beside the reader on the same executor.
  c->sender_done = false;
  c->join_timer.expires_at(Clock::time_point::max());
  net::co_spawn(ex, send_loop(sh, u, c), [c, &sh, who](std::exception_ptr e) {
    if (e) {
      try {
        std::rethrow_exception(e);
      } catch (const std::exception& x) {
        sh.problems.add(who + ": sender: " + x.what());
      }
      sh.counters.errors.fetch_add(1);
    }
    c->sender_done = true;
    c->join_timer.cancel();
  });

  // 4. Read every message until the stream closes.
  for (;;) {
    if (!co_await read_one(sh, *c, ec)) break;
    const int64_t now_ns = sh.since_t0(Clock::now());
    if (c->ws.got_binary()) {
      on_snapshot(sh, u, bytes_of(c->buffer), now_ns);
      continue;
    }
    sh.counters.text_in.fetch_add(1, std::memory_order_relaxed);
    auto msg = protocol::parse_server_message(text_of(c->buffer));
    if (!msg) {
      sh.counters.errors.fetch_add(1);
      sh.problems.add(who + ": server message: " + msg.error().message);
      continue;
    }
    if (auto* e = std::get_if<protocol::ErrorMessage>(&*msg)) {
      // server_shutdown at the end of a run is the server's business, not an error of ours.
      if (e->code != "server_shutdown" || !sh.stopping) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": error " + e->code + ": " + e->message);
      }
    } else if (auto* r = std::get_if<protocol::Redirect>(&*msg)) {
      std::string error;
      redirect = parse_ws_url(r->url, error);
      if (!redirect) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": redirect refused: " + error);
      }
      c->stop = StopReason::redirect;  // the sender closes; we read until the close comes back
      c->send_timer.cancel();
    }
  }
  // Our own close (redirect, echo mode's end) completes the pending read with operation_aborted
  // or closed; the server's close after bye with closed.
  const bool expected = (ec == websocket::error::closed || ec == net::error::operation_aborted) &&
                        (c->stop == StopReason::redirect || c->stop == StopReason::run_over);
  if (!expected && sh.stopping.load()) {
    // The run was over and this user was still reading a backlog when the stream went: not a
    // disconnect of the measured run, but worth a number.
    sh.counters.unclean_stops.fetch_add(1);
    if (c->stop == StopReason::none) c->stop = StopReason::broken;
  } else if (!expected) {
    sh.counters.disconnects.fetch_add(1);
    sh.problems.add(who + ": disconnected: " + describe(ec) + " (close " + std::to_string(c->ws.reason().code) +
                    " " + std::string(c->ws.reason().reason.data(), c->ws.reason().reason.size()) + ")");
    if (c->stop == StopReason::none) c->stop = StopReason::broken;
  }
  sh.counters.connected.fetch_sub(1);
  // 5. Wait for the sender before the connection goes away.
  c->send_timer.cancel();
  if (!c->sender_done) (void)co_await c->join_timer.async_wait(kTuple);
  beast::error_code ignored;
  lowest.socket().close(ignored);
  co_return expected && c->stop == StopReason::redirect ? redirect : std::nullopt;
}

}  // namespace

net::awaitable<void> run_user(SimShared& sh, SimUser& u) {
  auto ex = co_await net::this_coro::executor;
  // The ramp: user i connects at i / users of the ramp.
  net::steady_timer start(ex);
  const double at = sh.options.ramp * static_cast<double>(u.index) / static_cast<double>(sh.options.users);
  start.expires_at(sh.t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(at)));
  (void)co_await start.async_wait(kTuple);
  WsUrl url = sh.options.url;
  for (int hop = 0; hop <= kMaxRedirects && !sh.stopping; ++hop) {
    auto next = co_await run_connection(sh, u, url);
    if (!next) co_return;
    sh.counters.redirects.fetch_add(1);
    url = *next;
  }
}

}  // namespace embody::sim
