// The pacer: one coroutine per shard sends every welcomed user's pose frames at absolute deadlines
// (a missed deadline is skipped, not sent in a burst); deadlines that fall close together share one
// wake. At the stop it says bye for every user it still paces.
#include <algorithm>
#include <array>
#include <cmath>

#include <embody/protocol/message_json.hpp>
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/voice_frame.hpp>
#include "shard_impl.hpp"

namespace embody::sim {

namespace net = boost::asio;

namespace {

constexpr auto kMinPacerGap = std::chrono::microseconds(500);  // the pacer's wakes, at most 2000/s
constexpr size_t kPoseHeader = 6;  // 2 bytes (96 < 126: the length fits in the first) + masking key
constexpr size_t kHandsPoseHeader = 8;  // 128 > 125: 2 bytes, a 16-bit length, the masking key

// One pose frame of N bytes (96, or 128 with hands), encoded and masked in place on the stack.
template <size_t Header, size_t N>
struct PoseWire {
  std::array<uint8_t, Header + N> frame;
  void encode(const protocol::PoseFrame& pose, uint32_t key) {
    (void)ws::write_frame_header(frame.data(), ws::op_binary, N, key);
    const std::span<uint8_t, N> body(frame.data() + Header, N);
    protocol::encode_pose(pose, body);
    ws::mask_payload(body.data(), body.size(), key);
  }
};

}  // namespace

// A welcomed user joins the pacer at its own phase of the period (golden-ratio spread).
void Shard::Impl::start_sending(SimUser& u, const LinkPtr& l) {
  const double phase = std::fmod(0.5 + 0.6180339887498949 * static_cast<double>(u.index), 1.0);
  auto at = sh.t0 + std::chrono::duration_cast<Clock::duration>(period * phase);
  const auto now = Clock::now();
  if (at < now) at += ((now - at) / period + 1) * period;
  due.push_back({at, &u, l});
  std::push_heap(due.begin(), due.end(), later);
  if (at < pacer_wake) pacer_timer.cancel();
}

// The hot path: one pose frame, encoded and masked in place on the stack, one send.
void Shard::Impl::send_pose(SimUser& u, const LinkPtr& l, Clock::time_point now) {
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
  const uint32_t key = l->next_mask();
  PoseWire<kPoseHeader, protocol::kPoseFrameSize> plain;
  PoseWire<kHandsPoseHeader, protocol::kPoseFrameWithHandsSize> with_hands;
  std::span<const uint8_t> frame;
  if (sh.options.hands) {
    pose.hands = sim_hands(static_cast<double>(now_ns) / 1e9, u.index);
    with_hands.encode(pose, key);
    frame = with_hands.frame;
  } else {
    plain.encode(pose, key);
    frame = plain.frame;
  }
  u.sent_ns[pose.seq % SimUser::kRing] = now_ns;
  if (sh.in_window(now_ns)) ++u.poses_in_window;
  if (!write(l, u, frame.data(), frame.size())) return;
  bytes_out += sh.options.hands ? protocol::kPoseFrameWithHandsSize : protocol::kPoseFrameSize;
  ++poses;
  if (u.talker && now_ns >= u.next_voice_ns) send_voice(u, l, now_ns);
}

// A talker's voice frame, due every 20 ms and sent with the pose that follows its deadline (at
// 72 Hz, 0..14 ms late: a real client's packets jitter as much). The packet is noise of an Opus
// packet's size; capture_ms is the simulator's clock, so a listener can time its journey.
void Shard::Impl::send_voice(SimUser& u, const LinkPtr& l, int64_t now_ns) {
  constexpr int64_t kFrameNs = 20'000'000;
  constexpr size_t kPacketBytes = 60;
  u.next_voice_ns = std::max(u.next_voice_ns + kFrameNs, now_ns);
  const uint16_t seq = u.next_voice_seq++;
  std::array<uint8_t, kPacketBytes> packet;
  for (size_t i = 0; i < kPacketBytes; ++i) packet[i] = static_cast<uint8_t>(u.index * 131 + seq * 17 + i * 7);
  std::array<uint8_t, protocol::voice_frame_size(kPacketBytes)> frame;
  protocol::encode_voice({0, seq, static_cast<uint32_t>(now_ns / 1'000'000), packet}, frame);
  if (!send_frame(l, u, ws::op_binary, frame)) return;
  bytes_out += frame.size();
  ++voice_sent;
}

// Every user whose deadline has come: its pose, and its next deadline (late ones skip the periods
// they missed, counted as late sends).
void Shard::Impl::send_due_poses(Clock::time_point now) {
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
}

net::awaitable<void> Shard::Impl::pace() {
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
    send_due_poses(now);
    flush();
  }
  for (auto& d : due) say_goodbye(d.link, *d.user);
  due.clear();
  flush();
}

// The end of the run for one user: bye (the server removes us and closes with 1000), or in echo
// mode a close of our own.
void Shard::Impl::say_goodbye(const LinkPtr& l, const SimUser& u) {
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

}  // namespace embody::sim
