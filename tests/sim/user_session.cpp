#include "user_session.hpp"

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/this_coro.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket/detail/hybi13.hpp>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>

#include "message_json.hpp"
#include "message_parse.hpp"
#include "pose_frame.hpp"
#include "snapshot_frame.hpp"

namespace embody::sim {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

namespace {

constexpr auto kTuple = net::as_tuple(net::use_awaitable);
constexpr int kMaxRedirects = 3;
constexpr size_t kReadBuffer = 64 * 1024;     // one read takes every frame the socket holds
constexpr size_t kMaxMessage = 1 << 20;        // larger frames from the server are an error
constexpr uint32_t kFullDecodeEvery = 256;     // per user, one snapshot in 256 is decoded in full
constexpr auto kMinPacerGap = std::chrono::microseconds(500);  // the pacer's wakes, at most 2000/s
constexpr auto kConnectTimeout = std::chrono::seconds(20);     // a loaded machine is slow to accept
constexpr auto kCloseTimeout = std::chrono::seconds(5);        // close sent/received -> EOF

enum class StopReason { none, redirect, run_over, broken };

// RFC 6455 opcodes.
enum Opcode : uint8_t { op_continuation = 0, op_text = 1, op_binary = 2, op_close = 8, op_ping = 9, op_pong = 10 };

uint16_t get_u16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | p[1] << 8); }
uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 | static_cast<uint32_t>(p[2]) << 16 |
         static_cast<uint32_t>(p[3]) << 24;
}

// One user's WebSocket connection (client role, framing done here). Touched only from its
// shard's thread: by the user's reader coroutine and by the pacer.
struct Link {
  explicit Link(net::io_context& ioc) : socket(ioc), watchdog(ioc) {}
  tcp::socket socket;
  net::steady_timer watchdog;      // connect / welcome / close deadlines: cancels the socket
  bool timed_out = false;
  std::vector<uint8_t> in = std::vector<uint8_t>(kReadBuffer);
  size_t in_begin = 0, in_end = 0; // unparsed bytes are in[in_begin, in_end)
  std::vector<uint8_t> fragments;  // a fragmented message being put together (never seen in v1)
  uint8_t fragments_opcode = 0;    // 0: none open
  std::string out_pending;         // bytes the socket did not take at once: flush() writes them
  bool flushing = false;
  StopReason stop = StopReason::none;
  bool close_sent = false, close_received = false;
  bool ended = false;              // the reader is done: the pacer drops this user
  uint16_t close_code = 0;
  std::string close_reason;
  uint32_t mask_state = 1;         // xorshift32 for the frames' masking keys

  uint32_t next_mask() {
    mask_state ^= mask_state << 13;
    mask_state ^= mask_state >> 17;
    mask_state ^= mask_state << 5;
    return mask_state;
  }
};

// Writes the header of a masked client frame of `size` payload bytes into `h` (14 bytes at
// most); returns its length. The masking key is the last 4 bytes.
size_t frame_header(uint8_t* h, uint8_t opcode, size_t size, uint32_t key) {
  size_t n = 0;
  h[n++] = static_cast<uint8_t>(0x80 | opcode);
  if (size < 126) {
    h[n++] = static_cast<uint8_t>(0x80 | size);
  } else if (size <= 0xffff) {
    h[n++] = 0x80 | 126;
    h[n++] = static_cast<uint8_t>(size >> 8);
    h[n++] = static_cast<uint8_t>(size);
  } else {
    h[n++] = 0x80 | 127;
    for (int i = 7; i >= 0; --i) h[n++] = static_cast<uint8_t>(static_cast<uint64_t>(size) >> (8 * i));
  }
  std::memcpy(h + n, &key, 4);
  return n + 4;
}

void apply_mask(uint8_t* p, size_t n, uint32_t key) {
  uint8_t k[4];
  std::memcpy(k, &key, 4);
  for (size_t i = 0; i < n; ++i) p[i] ^= k[i & 3];
}

// One frame from the server, parsed in place.
struct FrameView {
  uint8_t opcode = 0;
  bool fin = false;
  std::span<const uint8_t> payload;
};
enum class Parse { incomplete, frame, bad };

// Parses the frame at p[0, n). incomplete: `needed` says how many bytes the frame takes, when
// known; frame: `used` bytes make it up; bad: `why` says what is wrong.
Parse parse_frame(const uint8_t* p, size_t n, FrameView& f, size_t& used, size_t& needed, std::string& why) {
  needed = 0;
  if (n < 2) return Parse::incomplete;
  if (p[0] & 0x70) {
    why = "frame with RSV bits set (no extension was negotiated)";
    return Parse::bad;
  }
  if (p[1] & 0x80) {
    why = "masked frame from the server";
    return Parse::bad;
  }
  uint64_t len = p[1] & 0x7f;
  size_t at = 2;
  if (len == 126) {
    if (n < 4) return Parse::incomplete;
    len = static_cast<uint64_t>(p[2]) << 8 | p[3];
    at = 4;
  } else if (len == 127) {
    if (n < 10) return Parse::incomplete;
    len = 0;
    for (size_t i = 0; i < 8; ++i) len = len << 8 | p[2 + i];
    at = 10;
  }
  if (len > kMaxMessage) {
    why = "frame of " + std::to_string(len) + " bytes";
    return Parse::bad;
  }
  if (n - at < len) {
    needed = at + static_cast<size_t>(len);
    return Parse::incomplete;
  }
  f.opcode = p[0] & 0x0f;
  f.fin = (p[0] & 0x80) != 0;
  f.payload = {p + at, static_cast<size_t>(len)};
  used = at + static_cast<size_t>(len);
  return Parse::frame;
}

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

}  // namespace

struct Shard::Impl {
  Impl(SimShared& shared, net::io_context& context)
      : sh(shared),
        ioc(context),
        pacer_timer(context),
        period(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / shared.options.rate))) {}

  // A welcomed user's next pose deadline; `due` is a min-heap of them.
  struct Due {
    Clock::time_point at;
    SimUser* user;
    std::shared_ptr<Link> link;
  };
  static bool later(const Due& a, const Due& b) { return a.at > b.at; }

  SimShared& sh;
  net::io_context& ioc;
  net::steady_timer pacer_timer;
  Clock::time_point pacer_wake = Clock::time_point::max();
  Clock::duration period;
  std::vector<Due> due;
  protocol::Snapshot scratch;  // the sampled full decodes
  // The hot counters, added to sh.counters by flush_counters (no shared cache line per frame).
  uint64_t snapshots = 0, bytes_in = 0, poses = 0, bytes_out = 0;

  void flush() {
    auto add = [](std::atomic<uint64_t>& to, uint64_t& from) {
      if (from) to.fetch_add(from, std::memory_order_relaxed);
      from = 0;
    };
    add(sh.counters.snapshots, snapshots);
    add(sh.counters.bytes_in, bytes_in);
    add(sh.counters.poses, poses);
    add(sh.counters.bytes_out, bytes_out);
  }

  void arm_watchdog(const std::shared_ptr<Link>& l, Clock::duration d) {
    l->watchdog.expires_after(d);
    l->watchdog.async_wait([l](beast::error_code ec) {
      if (ec) return;
      l->timed_out = true;
      beast::error_code ignored;
      l->socket.cancel(ignored);
    });
  }

  // The link cannot be written: the reader's pending read ends (operation_aborted) and the
  // reader counts the disconnect; the cause is named here.
  void broken(Link& l, const SimUser& u, const std::string& why) {
    if (l.stop == StopReason::none && !sh.stopping.load())
      sh.problems.add("user " + std::to_string(u.index) + ": " + why);
    if (l.stop == StopReason::none) l.stop = StopReason::broken;
    beast::error_code ignored;
    l.socket.cancel(ignored);
  }

  // Writes a whole frame: at once as far as the socket takes it, the rest (and everything after
  // it, in order) through flush(). Returns false when the link is broken.
  bool write(const std::shared_ptr<Link>& l, const SimUser& u, const uint8_t* p, size_t n) {
    if (l->ended || l->stop == StopReason::broken) return false;
    if (l->flushing) {
      l->out_pending.append(reinterpret_cast<const char*>(p), n);
      return true;
    }
    beast::error_code ec;
    size_t written = l->socket.write_some(net::buffer(p, n), ec);
    if (ec == net::error::would_block || ec == net::error::try_again) {
      ec = {};
      written = 0;
    }
    if (ec) {
      broken(*l, u, "write: " + ec.message());
      return false;
    }
    if (written < n) {
      l->out_pending.assign(reinterpret_cast<const char*>(p) + written, n - written);
      l->flushing = true;
      net::co_spawn(ioc, flush_link(l, u), [](std::exception_ptr) {});
    }
    return true;
  }

  net::awaitable<void> flush_link(std::shared_ptr<Link> l, const SimUser& u) {
    while (!l->out_pending.empty()) {
      std::string chunk;
      chunk.swap(l->out_pending);
      auto [ec, n] = co_await net::async_write(l->socket, net::buffer(chunk), kTuple);
      if (ec) {
        l->out_pending.clear();
        broken(*l, u, "write: " + ec.message());
        break;
      }
    }
    l->flushing = false;
  }

  // A control or text frame (masked, as a client must).
  bool send_frame(const std::shared_ptr<Link>& l, const SimUser& u, uint8_t opcode, std::span<const uint8_t> payload) {
    std::vector<uint8_t> frame(14 + payload.size());
    const uint32_t key = l->next_mask();
    const size_t h = frame_header(frame.data(), opcode, payload.size(), key);
    std::memcpy(frame.data() + h, payload.data(), payload.size());
    apply_mask(frame.data() + h, payload.size(), key);
    return write(l, u, frame.data(), h + payload.size());
  }
  bool send_text(const std::shared_ptr<Link>& l, const SimUser& u, std::string_view text) {
    if (!send_frame(l, u, op_text, {reinterpret_cast<const uint8_t*>(text.data()), text.size()})) return false;
    bytes_out += text.size();
    return true;
  }
  void send_close(const std::shared_ptr<Link>& l, const SimUser& u, uint16_t code) {
    if (l->close_sent) return;
    l->close_sent = true;
    const uint8_t payload[2] = {static_cast<uint8_t>(code >> 8), static_cast<uint8_t>(code)};
    (void)send_frame(l, u, op_close, payload);
    arm_watchdog(l, kCloseTimeout);
  }

  // The end of the run for one user: bye (the server removes us and closes with 1000), or in
  // echo mode a close of our own.
  void say_goodbye(const std::shared_ptr<Link>& l, const SimUser& u) {
    if (l->stop != StopReason::none || l->ended) return;
    l->stop = StopReason::run_over;
    if (sh.options.mode == SimMode::embody) {
      static const std::string bye = protocol::to_json(protocol::Bye{});
      (void)send_text(l, u, bye);
      arm_watchdog(l, kCloseTimeout);
    } else {
      send_close(l, u, 1000);
    }
  }

  // A welcomed user joins the pacer at its own phase of the period (golden-ratio spread).
  void start_sending(SimUser& u, const std::shared_ptr<Link>& l) {
    const double phase = std::fmod(0.5 + 0.6180339887498949 * static_cast<double>(u.index), 1.0);
    auto at = sh.t0 + std::chrono::duration_cast<Clock::duration>(period * phase);
    const auto now = Clock::now();
    if (at < now) at += ((now - at) / period + 1) * period;
    due.push_back({at, &u, l});
    std::push_heap(due.begin(), due.end(), later);
    if (at < pacer_wake) pacer_timer.cancel();
  }

  void send_pose(SimUser& u, const std::shared_ptr<Link>& l, Clock::time_point now) {
    if (l->flushing) {
      // The socket is full (the server does not read): latest wins, this pose is dropped.
      sh.counters.blocked_sends.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const MotionSource& motion = *sh.motions[u.index % sh.motions.size()];
    const int64_t now_ns = sh.since_t0(now);
    protocol::PoseFrame pose;
    motion.sample(static_cast<double>(now_ns) / 1e9, u.index, pose);
    pose.seq = u.next_seq++;
    pose.client_time_ms = static_cast<uint32_t>(now_ns / 1'000'000);
    std::array<uint8_t, 6 + protocol::kPoseFrameSize> frame;
    const uint32_t key = l->next_mask();
    (void)frame_header(frame.data(), op_binary, protocol::kPoseFrameSize, key);
    protocol::encode_pose(pose, std::span<uint8_t, protocol::kPoseFrameSize>(frame.data() + 6, protocol::kPoseFrameSize));
    apply_mask(frame.data() + 6, protocol::kPoseFrameSize, key);
    u.sent_ns[pose.seq % SimUser::kRing] = now_ns;
    if (sh.in_window(now_ns)) ++u.poses_in_window;
    if (!write(l, u, frame.data(), frame.size())) return;
    bytes_out += protocol::kPoseFrameSize;
    ++poses;
  }

  // Sends every welcomed user's pose frames at absolute deadlines (a missed deadline is skipped,
  // not sent in a burst); deadlines that fall close together share one wake.
  net::awaitable<void> pace() {
    Clock::time_point last_wake{};
    while (!sh.stopping.load(std::memory_order_relaxed)) {
      const auto wake = due.empty() ? Clock::now() + std::chrono::milliseconds(20)
                                    : std::max(due.front().at, last_wake + kMinPacerGap);
      pacer_wake = wake;
      pacer_timer.expires_at(wake);
      (void)co_await pacer_timer.async_wait(kTuple);
      pacer_wake = Clock::time_point::max();
      if (sh.stopping.load(std::memory_order_relaxed)) break;
      const auto now = Clock::now();
      last_wake = now;
      while (!due.empty() && due.front().at <= now) {
        std::pop_heap(due.begin(), due.end(), later);
        Due d = std::move(due.back());
        due.pop_back();
        if (d.link->stop != StopReason::none || d.link->ended) continue;  // closed or redirected
        if (now - d.at >= period) {
          const auto behind = (now - d.at) / period;
          sh.counters.late_sends.fetch_add(static_cast<uint64_t>(behind), std::memory_order_relaxed);
          d.at += behind * period;
        }
        send_pose(*d.user, d.link, now);
        d.at += period;
        due.push_back(std::move(d));
        std::push_heap(due.begin(), due.end(), later);
      }
      flush();
    }
    for (auto& d : due) say_goodbye(d.link, *d.user);
    due.clear();
    flush();
  }

  // A snapshot: check its layout, find this user's entry and its ack (no decode; one in
  // kFullDecodeEvery is decoded in full as well).
  void on_snapshot(SimUser& u, std::span<const uint8_t> b, int64_t now_ns) {
    if (sh.options.mode == SimMode::echo) {
      // The floor's reply carries the pose's header back: seq at bytes 2..3.
      if (b.size() < 4) {
        sh.counters.errors.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      count_snapshot(u, 0, now_ns);
      on_ack(sh, u, get_u16(b.data() + 2), now_ns);
      return;
    }
    auto bad = [&](const std::string& why) {
      sh.counters.errors.fetch_add(1, std::memory_order_relaxed);
      sh.problems.add("snapshot: " + why);
    };
    if (b.size() < protocol::kSnapshotHeaderSize || b[0] != 2) return bad("not a snapshot header");
    const uint8_t* p = b.data();
    const size_t count = get_u16(p + 2);
    const uint32_t tick = get_u32(p + 4);
    std::optional<uint16_t> ack;
    size_t at = protocol::kSnapshotHeaderSize;
    for (size_t i = 0; i < count; ++i) {
      if (b.size() - at < protocol::kSnapshotEntryFixedSize) return bad("entry " + std::to_string(i) + " truncated");
      const uint8_t bones = p[at + 6];
      if (bones > protocol::kMaxSnapshotBones) return bad("entry " + std::to_string(i) + ": bone_count " + std::to_string(bones));
      const size_t size = protocol::snapshot_entry_size(bones);
      if (b.size() - at < size) return bad("entry " + std::to_string(i) + " truncated");
      if (!ack && get_u32(p + at) == u.id) ack = get_u16(p + at + 4);
      at += size;
    }
    if (at != b.size()) return bad(std::to_string(b.size() - at) + " bytes after the last entry");
    if ((tick + u.index) % kFullDecodeEvery == 0) {
      auto r = protocol::decode_snapshot(b, scratch);
      if (!r) return bad(r.error().message);
    }
    count_snapshot(u, tick, now_ns);
    if (!ack) {
      sh.counters.missing_self.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    on_ack(sh, u, *ack, now_ns);
  }

  void count_snapshot(SimUser& u, uint32_t tick, int64_t now_ns) {
    ++snapshots;
    if (!sh.in_window(now_ns)) return;
    if (u.received == 0) {
      u.first_tick = tick;
      u.first_ns = now_ns;
    }
    ++u.received;
    u.last_tick = tick;
    u.last_ns = now_ns;
  }

  net::awaitable<std::optional<WsUrl>> run_connection(SimUser& u, const WsUrl& url);
  net::awaitable<void> run_user(SimUser& u);
};

namespace {

// What one connection's reader has seen so far.
struct ReadState {
  bool welcomed = false;
  bool refused = false;             // an error before welcome: this user gives up
  std::optional<WsUrl> redirect;    // the server sent one: reconnect there after the close
  bool end = false;                 // stop reading now (a protocol error, a refusal)
};

}  // namespace

net::awaitable<std::optional<WsUrl>> Shard::Impl::run_connection(SimUser& u, const WsUrl& url) {
  auto l = std::make_shared<Link>(ioc);
  l->mask_state = static_cast<uint32_t>(0x9e3779b9u ^ (u.index * 2654435761u)) | 1u;
  const std::string who = "user " + std::to_string(u.index);
  auto fail_connect = [&](const std::string& what) {
    sh.counters.connect_failures.fetch_add(1);
    sh.problems.add(who + ": " + what);
  };

  // 1. TCP and the WebSocket upgrade, within kConnectTimeout.
  tcp::resolver resolver(ioc);
  auto [rec, endpoints] = co_await resolver.async_resolve(url.host, std::to_string(url.port), kTuple);
  if (rec) {
    fail_connect("resolve " + url.host + ": " + rec.message());
    co_return std::nullopt;
  }
  arm_watchdog(l, kConnectTimeout);
  auto [cec, ep] = co_await net::async_connect(l->socket, endpoints, kTuple);
  if (cec) {
    l->watchdog.cancel();
    fail_connect("connect " + url.text() + ": " + cec.message());
    co_return std::nullopt;
  }
  l->socket.set_option(tcp::no_delay(true));
  {
    beast::websocket::detail::sec_ws_key_type key;
    beast::websocket::detail::make_sec_ws_key(key);
    http::request<http::empty_body> req{http::verb::get, url.target, 11};
    req.set(http::field::host, url.host + ":" + std::to_string(url.port));
    req.set(http::field::upgrade, "websocket");
    req.set(http::field::connection, "Upgrade");
    req.set(http::field::sec_websocket_key, std::string_view(key.data(), key.size()));
    req.set(http::field::sec_websocket_version, "13");
    req.set(http::field::user_agent, "embody-sim");
    auto [wec, wn] = co_await http::async_write(l->socket, req, kTuple);
    beast::flat_buffer buffer;
    http::response_parser<http::empty_body> parser;
    beast::error_code hec = wec;
    if (!hec) std::tie(hec, std::ignore) = co_await http::async_read(l->socket, buffer, parser, kTuple);
    if (hec) {
      l->watchdog.cancel();
      fail_connect("websocket handshake: " + hec.message());
      co_return std::nullopt;
    }
    const auto& res = parser.get();
    beast::websocket::detail::sec_ws_accept_type accept;
    beast::websocket::detail::make_sec_ws_accept(accept, std::string_view(key.data(), key.size()));
    const auto got = res[http::field::sec_websocket_accept];
    if (res.result() != http::status::switching_protocols ||
        std::string_view(got.data(), got.size()) != std::string_view(accept.data(), accept.size())) {
      l->watchdog.cancel();
      fail_connect("websocket handshake: HTTP " + std::to_string(res.result_int()) + " " +
                   std::string(res.reason().data(), res.reason().size()));
      co_return std::nullopt;
    }
    // Bytes after the response are the first frames.
    const auto rest = buffer.cdata();
    if (rest.size() > l->in.size()) l->in.resize(rest.size());
    std::memcpy(l->in.data(), rest.data(), rest.size());
    l->in_end = rest.size();
  }
  l->socket.non_blocking(true);

  // 2. hello (embody mode); welcome comes through the read loop below.
  ReadState st;
  if (sh.options.mode == SimMode::embody) {
    protocol::Hello hello;
    hello.name = "sim-" + std::to_string(u.index);
    hello.room = sh.options.room_prefix + std::to_string(u.room);
    hello.avatar = sh.options.avatar;
    if (!send_text(l, u, protocol::to_json(hello))) {
      l->watchdog.cancel();
      fail_connect("hello: not written");
      co_return std::nullopt;
    }
  } else {
    st.welcomed = true;
  }
  auto on_welcomed = [&] {
    l->watchdog.cancel();
    u.welcomed = true;
    sh.counters.connected.fetch_add(1);
    sh.counters.ever_connected.fetch_add(1);
    if (sh.stopping.load()) say_goodbye(l, u);
    else start_sending(u, l);
  };
  if (st.welcomed) on_welcomed();

  // 3. Read every frame until the stream closes.
  auto on_message = [&](uint8_t opcode, std::span<const uint8_t> payload, int64_t now_ns) {
    if (opcode == op_binary) {
      bytes_in += payload.size();
      if (st.welcomed) on_snapshot(u, payload, now_ns);  // a snapshot can only follow welcome
      return;
    }
    bytes_in += payload.size();
    sh.counters.text_in.fetch_add(1, std::memory_order_relaxed);
    auto msg = protocol::parse_server_message({reinterpret_cast<const char*>(payload.data()), payload.size()});
    if (!msg) {
      sh.counters.errors.fetch_add(1);
      sh.problems.add(who + ": server message: " + msg.error().message);
      return;
    }
    if (auto* w = std::get_if<protocol::Welcome>(&*msg)) {
      if (st.welcomed) return;
      u.id = w->id;
      sh.counters.tick_rate.store(w->tick_rate, std::memory_order_relaxed);
      st.welcomed = true;
      on_welcomed();
    } else if (auto* e = std::get_if<protocol::ErrorMessage>(&*msg)) {
      if (!st.welcomed) {
        sh.counters.errors.fetch_add(1);
        sh.counters.connect_failures.fetch_add(1);
        sh.problems.add(who + ": hello refused: " + e->code + ": " + e->message);
        st.refused = true;
        st.end = true;
        if (!e->fatal) send_close(l, u, 1000);
        return;
      }
      // server_shutdown at the end of a run is the server's business, not an error of ours.
      if (e->code != "server_shutdown" || !sh.stopping) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": error " + e->code + ": " + e->message);
      }
    } else if (auto* r = std::get_if<protocol::Redirect>(&*msg)) {
      std::string error;
      st.redirect = parse_ws_url(r->url, error);
      if (!st.redirect) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": redirect refused: " + error);
      }
      // The pacer drops us; we close and read until the close comes back.
      if (l->stop == StopReason::none) l->stop = StopReason::redirect;
      send_close(l, u, 1000);
    }
  };
  auto on_frame = [&](const FrameView& f, int64_t now_ns) {
    if (f.opcode & 0x8) {
      if (!f.fin || f.payload.size() > 125) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": control frame fragmented or over 125 bytes");
        st.end = true;
        return;
      }
      if (f.opcode == op_close) {
        l->close_received = true;
        if (f.payload.size() >= 2) {
          l->close_code = static_cast<uint16_t>(f.payload[0] << 8 | f.payload[1]);
          l->close_reason.assign(reinterpret_cast<const char*>(f.payload.data()) + 2, f.payload.size() - 2);
        }
        send_close(l, u, l->close_code ? l->close_code : 1000);  // the reply; then the server closes TCP
      } else if (f.opcode == op_ping) {
        (void)send_frame(l, u, op_pong, f.payload);
      } else if (f.opcode != op_pong) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": control opcode " + std::to_string(f.opcode));
        st.end = true;
      }
      return;
    }
    if (f.opcode == op_continuation) {
      if (!l->fragments_opcode) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": continuation frame without a message");
        st.end = true;
        return;
      }
      l->fragments.insert(l->fragments.end(), f.payload.begin(), f.payload.end());
      if (f.fin) {
        on_message(l->fragments_opcode, l->fragments, now_ns);
        l->fragments.clear();
        l->fragments_opcode = 0;
      }
      return;
    }
    if ((f.opcode != op_text && f.opcode != op_binary) || l->fragments_opcode) {
      sh.counters.errors.fetch_add(1);
      sh.problems.add(who + ": unexpected opcode " + std::to_string(f.opcode));
      st.end = true;
      return;
    }
    if (f.fin) return on_message(f.opcode, f.payload, now_ns);
    l->fragments_opcode = f.opcode;
    l->fragments.assign(f.payload.begin(), f.payload.end());
  };

  if (!st.welcomed) arm_watchdog(l, kConnectTimeout);
  beast::error_code ec;
  int64_t now_ns = sh.since_t0(Clock::now());
  for (;;) {
    size_t needed = 0;
    while (!st.end) {
      FrameView f;
      size_t used = 0;
      std::string why;
      const Parse r = parse_frame(l->in.data() + l->in_begin, l->in_end - l->in_begin, f, used, needed, why);
      if (r == Parse::incomplete) break;
      if (r == Parse::bad) {
        sh.counters.errors.fetch_add(1);
        sh.problems.add(who + ": " + why);
        st.end = true;
        break;
      }
      l->in_begin += used;
      on_frame(f, now_ns);
    }
    if (st.end) break;
    // Keep the unparsed tail at the front; grow only for a frame larger than the buffer.
    if (l->in_begin > 0) {
      std::memmove(l->in.data(), l->in.data() + l->in_begin, l->in_end - l->in_begin);
      l->in_end -= l->in_begin;
      l->in_begin = 0;
    }
    if (needed > l->in.size()) l->in.resize(needed);
    auto [e, n] = co_await l->socket.async_read_some(net::buffer(l->in.data() + l->in_end, l->in.size() - l->in_end), kTuple);
    if (e) {
      ec = e;
      break;
    }
    l->in_end += n;
    now_ns = sh.since_t0(Clock::now());
  }
  l->ended = true;
  l->watchdog.cancel();
  beast::error_code ignored;
  l->socket.close(ignored);
  if (!st.welcomed) {
    if (!st.refused && !st.redirect)
      fail_connect("before welcome: " + std::string(l->timed_out ? "timed out" : ec.message()) + " (close " +
                   std::to_string(l->close_code) + " " + l->close_reason + ")");
    co_return st.refused ? std::nullopt : st.redirect;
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
    sh.problems.add(who + ": disconnected: " + (l->timed_out ? std::string("timed out") : ec.message()) +
                    " (close " + std::to_string(l->close_code) + " " + l->close_reason + ")");
  }
  sh.counters.connected.fetch_sub(1);
  co_return expected && l->stop == StopReason::redirect ? st.redirect : std::nullopt;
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
