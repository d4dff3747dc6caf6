// The malformed actors: welcomed sessions that now and then send what the protocol refuses (bad
// JSON, wrong shapes and fields, invalid and short pose frames, bad hands blocks, bad voice frames, a snapshot, an
// oversized text, text that is not UTF-8, an unmasked frame). After a refusal that is not fatal the session must
// still work (a ping gets its pong); after a fatal one the server must close it.
#include "chaos_actor_base.hpp"
#include <embody/protocol/message_json.hpp>

namespace embody::sim::chaos {

namespace {

std::span<const uint8_t> bytes_of(const std::string& s) { return {reinterpret_cast<const uint8_t*>(s.data()), s.size()}; }

protocol::PoseFrame valid_pose(const ActorEnv& env, Session& s) {
  protocol::PoseFrame pose;
  env.motion.sample(env.book.now_s(), s.actor, pose);
  pose.seq = s.seq++;
  return pose;
}

// The bytes of one malformed message of kind `k`, and whether they go out raw (the frame itself
// is the fault) or through the WebSocket layer as a text or binary message.
struct Malformed {
  enum Via { text, binary, raw } via = text;
  std::vector<uint8_t> bytes;
};

// A pose frame with a bad hands block (the "hands" extension, PROTOCOL.md 4.4): a version the
// server does not know, reserved hand_flags bits, or a byte short of the 128 its flag promises.
Malformed bad_hands_frame(protocol::PoseFrame pose, MalformedKind k) {
  pose.hands = protocol::HandsBlock{};
  auto frame = protocol::encode_pose_with_hands(pose);
  if (k == MalformedKind::pose_hands_version) frame[protocol::kPoseFrameSize + protocol::hands_offset::version] = 2;
  if (k == MalformedKind::pose_hands_reserved) frame[protocol::kPoseFrameSize + protocol::hands_offset::flags] = 0x0c;
  const size_t n = k == MalformedKind::pose_hands_short ? frame.size() - 1 : frame.size();
  return {Malformed::binary, std::vector<uint8_t>(frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(n))};
}

Malformed make_malformed(const ActorEnv& env, Session& s, MalformedKind k, uint32_t key) {
  auto text = [](const std::string& t) { return Malformed{Malformed::text, {t.begin(), t.end()}}; };
  switch (k) {
    case MalformedKind::bad_json: return text(R"({"type":"ping","t":)");
    case MalformedKind::not_an_object: return text("[1,2,3]");
    case MalformedKind::unknown_type: return text(R"({"type":"dance"})");
    case MalformedKind::missing_field: return text(R"({"type":"ping"})");
    case MalformedKind::bad_field: return text(R"({"type":"calibrate","height":9})");
    case MalformedKind::deep_json: return text(R"({"type":"ping","t":1,"x":[[[[[[[[[[[[1]]]]]]]]]]]]})");
    case MalformedKind::json_too_large: return text(R"({"type":"ping","t":1,"pad":")" + std::string(3000, 'x') + "\"}");
    case MalformedKind::bad_utf8: {
      const std::string t = "{\"type\":\"ping\",\"t\":\"\xc3\x28\"}";
      return {Malformed::raw, client_frame(1, bytes_of(t), key)};
    }
    case MalformedKind::unmasked_frame: {
      const std::string t = protocol::to_json(protocol::Ping{1});
      return {Malformed::raw, client_frame(1, bytes_of(t), 0, false)};
    }
    case MalformedKind::binary_kind_2: {
      // A snapshot (kind 2) from the protocol library: a kind a client may not send.
      std::array<uint8_t, 64> buffer{};
      protocol::SnapshotWriter w(buffer);
      (void)w.begin(1, 0);
      auto snap = w.finish();
      return {Malformed::binary, snap ? std::vector<uint8_t>(snap.value().begin(), snap.value().end()) : std::vector<uint8_t>{}};
    }
    case MalformedKind::pose_hands_version:
    case MalformedKind::pose_hands_reserved:
    case MalformedKind::pose_hands_short: return bad_hands_frame(valid_pose(env, s), k);
    case MalformedKind::voice_too_large: return {Malformed::binary, voice_bytes(env, s, 592)};
    case MalformedKind::voice_flags: {
      auto frame = voice_bytes(env, s);
      frame[protocol::voice_frame_offset::flags] = 0x40;
      return {Malformed::binary, frame};
    }
    default: break;
  }
  auto pose = valid_pose(env, s);
  // Bits 4-7 are reserved (bit 3 says a hands block follows: on a 96-byte frame, fatal).
  if (k == MalformedKind::pose_reserved_flags) pose.flags |= 0x30;
  if (k == MalformedKind::pose_not_unit) {
    pose.flags |= protocol::pose_head_valid;
    pose.head.rotation = {0, 0, 0, 2};
  }
  const auto frame = protocol::encode_pose(pose);
  const size_t n = k == MalformedKind::pose_short ? frame.size() - 1 : frame.size();
  return {Malformed::binary, std::vector<uint8_t>(frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(n))};
}

net::awaitable<bool> send_malformed(ActorEnv& env, const SessionPtr& s, MalformedKind k, ChaosRng& rng) {
  env.book.count(Op::malformed);
  const Malformed m = make_malformed(env, *s, k, static_cast<uint32_t>(rng.next()));
  if (m.via == Malformed::raw) co_return co_await s->link.write_raw(m.bytes);
  if (m.via == Malformed::binary) co_return co_await s->link.send_binary(m.bytes);
  const std::string_view t(reinterpret_cast<const char*>(m.bytes.data()), m.bytes.size());
  co_return co_await s->link.send_text(t);
}

// After message `k`: fatal ones must be closed by the server, the rest must leave a session
// that still answers a ping. false: the session is over.
net::awaitable<bool> check_after(ActorEnv& env, const SessionPtr& s, MalformedKind k) {
  const std::string what = s->who() + ": after " + std::string(malformed_name(k));
  if (k == MalformedKind::bad_utf8) {
    // Beast's UTF-8 check closes (1007) where a server parses first and answers bad_json: both fine.
    (void)co_await wait_for([&] { return s->ended; }, 0.3);
    co_return !s->ended;
  }
  if (malformed_is_fatal(k)) {
    if (!co_await wait_for([&] { return s->ended; }, 5.0))
      env.book.finding("not_closed_after_fatal", what + " the server did not close within 5 s");
    co_return false;
  }
  const uint64_t pongs = s->pongs;
  env.book.count(Op::ping);
  const std::string ping = protocol::to_json(protocol::Ping{2});
  (void)co_await s->link.send_text(ping);
  if (co_await wait_for([&] { return s->pongs > pongs || s->ended; }, 3.0) && !s->ended) co_return true;
  // Closed for it: fine only as the error budget's 1008 (or a finding of the reader already).
  if (!s->ended) env.book.finding("session_unusable", what + " no pong within 3 s");
  co_return false;
}

}  // namespace

net::awaitable<void> malformed_episode(ActorEnv& env, const SessionPtr& s, ChaosRng& rng) {
  const std::string room = room_name(pick_room(rng, env.options.rooms, true), env.options.rooms);
  if (!co_await open_session(env, s, room, 0, true)) {
    co_await leave(env, s, CloseStyle::fin);
    co_return;
  }
  const uint64_t count = 1 + rng.below(5);
  bool alive = true;
  for (uint64_t i = 0; i < count && alive && running(env.book); ++i) {
    const MalformedKind k = pick_malformed(rng);
    alive = co_await send_malformed(env, s, k, rng) && co_await check_after(env, s, k);
    if (alive) co_await sleep_for(rng.uniform(0.15, 0.6));  // far below the error budget (20/s)
  }
  co_await leave(env, s, pick_close(rng));
}

}  // namespace embody::sim::chaos
