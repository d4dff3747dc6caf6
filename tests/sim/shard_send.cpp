// Writing to a user's link: a frame goes out with one non-blocking send; what the socket does not
// take is queued and written by a coroutine (flush_link), in order with everything after it.
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/write.hpp>
#include <cstring>

#include "shard_impl.hpp"

namespace embody::sim {

namespace net = boost::asio;
using error_code = boost::system::error_code;

void Shard::Impl::arm_watchdog(const LinkPtr& l, Clock::duration d) {
  l->watchdog.expires_after(d);
  l->watchdog.async_wait([l](error_code ec) {
    if (ec) return;
    l->timed_out = true;
    error_code ignored;
    l->socket.cancel(ignored);
  });
}

// The link cannot be written: the reader's pending read ends (operation_aborted) and the reader
// counts the disconnect; the cause is named here.
void Shard::Impl::broken(Link& l, const SimUser& u, const std::string& why) {
  if (l.stop == StopReason::none && !sh.stopping.load()) sh.problems.add(who(u) + ": " + why);
  if (l.stop == StopReason::none) l.stop = StopReason::broken;
  error_code ignored;
  l.socket.cancel(ignored);
}

// Writes a whole frame: at once as far as the socket takes it, the rest (and everything after it,
// in order) through flush_link. Returns false when the link is broken.
bool Shard::Impl::write(const LinkPtr& l, const SimUser& u, const uint8_t* p, size_t n) {
  if (l->ended || l->stop == StopReason::broken) return false;
  if (l->flushing) {
    l->out_pending.append(reinterpret_cast<const char*>(p), n);
    return true;
  }
  error_code ec;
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

net::awaitable<void> Shard::Impl::flush_link(LinkPtr l, const SimUser& u) {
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

// A control or text frame (masked, as a client must), put together in the link's own buffer.
bool Shard::Impl::send_frame(const LinkPtr& l, const SimUser& u, uint8_t opcode, std::span<const uint8_t> payload) {
  l->frame_out.resize(ws::kMaxFrameHeader + payload.size());
  const size_t n = ws::encode_frame(l->frame_out.data(), opcode, payload, l->next_mask());
  return write(l, u, l->frame_out.data(), n);
}

bool Shard::Impl::send_text(const LinkPtr& l, const SimUser& u, std::string_view text) {
  if (!send_frame(l, u, ws::op_text, {reinterpret_cast<const uint8_t*>(text.data()), text.size()})) return false;
  bytes_out += text.size();
  return true;
}

void Shard::Impl::send_close(const LinkPtr& l, const SimUser& u, uint16_t code) {
  if (l->close_sent) return;
  l->close_sent = true;
  const uint8_t payload[2] = {static_cast<uint8_t>(code >> 8), static_cast<uint8_t>(code)};
  (void)send_frame(l, u, ws::op_close, payload);
  arm_watchdog(l, kCloseTimeout);
}

}  // namespace embody::sim
