// What the server sends a user: frames (control frames answered, fragments put together), its
// control messages (welcome, error, redirect), snapshots (checked and searched for the user's own
// ack, one in kFullDecodeEvery decoded in full) and, from the acks, the pose latency.
#include <embody/protocol/byte_io.hpp>
#include <embody/protocol/message_parse.hpp>
#include <embody/protocol/pose_frame.hpp>
#include "shard_impl.hpp"
#include <embody/protocol/snapshot_scan.hpp>

namespace embody::sim {

namespace {

constexpr uint32_t kFullDecodeEvery = 256;  // per user, one snapshot in 256 is decoded in full

}  // namespace

void Shard::Impl::report_error(const SimUser& u, const std::string& what) {
  sh.counters.errors.fetch_add(1);
  sh.problems.add(who(u) + ": " + what);
}

void Shard::Impl::on_frame(const LinkPtr& l, SimUser& u, const ws::Frame& f, int64_t now_ns) {
  if (ws::is_control(f.opcode)) return on_control_frame(l, u, f);
  on_data_frame(l, u, f, now_ns);
}

void Shard::Impl::on_control_frame(const LinkPtr& l, SimUser& u, const ws::Frame& f) {
  if (!f.fin || f.payload.size() > ws::kMaxControlPayload) {
    report_error(u, "control frame fragmented or over 125 bytes");
    l->stop_reading = true;
    return;
  }
  if (f.opcode == ws::op_close) {
    l->close_received = true;
    if (f.payload.size() >= 2) {
      l->close_code = static_cast<uint16_t>(f.payload[0] << 8 | f.payload[1]);
      l->close_reason.assign(reinterpret_cast<const char*>(f.payload.data()) + 2, f.payload.size() - 2);
    }
    send_close(l, u, l->close_code ? l->close_code : 1000);  // the reply; then the server closes TCP
  } else if (f.opcode == ws::op_ping) {
    (void)send_frame(l, u, ws::op_pong, f.payload);
  } else if (f.opcode != ws::op_pong) {
    report_error(u, "control opcode " + std::to_string(f.opcode));
    l->stop_reading = true;
  }
}

// Text and binary frames, and the continuations of a fragmented one (the server sends none in
// v1, but a client must take them).
void Shard::Impl::on_data_frame(const LinkPtr& l, SimUser& u, const ws::Frame& f, int64_t now_ns) {
  if (f.opcode == ws::op_continuation) {
    if (!l->fragments_opcode) {
      report_error(u, "continuation frame without a message");
      l->stop_reading = true;
      return;
    }
    l->fragments.insert(l->fragments.end(), f.payload.begin(), f.payload.end());
    if (f.fin) {
      on_message(l, u, l->fragments_opcode, l->fragments, now_ns);
      l->fragments.clear();
      l->fragments_opcode = 0;
    }
    return;
  }
  if ((f.opcode != ws::op_text && f.opcode != ws::op_binary) || l->fragments_opcode) {
    report_error(u, "unexpected opcode " + std::to_string(f.opcode));
    l->stop_reading = true;
    return;
  }
  if (f.fin) return on_message(l, u, f.opcode, f.payload, now_ns);
  l->fragments_opcode = f.opcode;
  l->fragments.assign(f.payload.begin(), f.payload.end());
}

void Shard::Impl::on_message(const LinkPtr& l, SimUser& u, uint8_t opcode, std::span<const uint8_t> payload,
                             int64_t now_ns) {
  bytes_in += payload.size();
  if (opcode == ws::op_binary) {
    if (l->welcomed) on_snapshot(u, payload, now_ns);  // a snapshot can only follow welcome
    return;
  }
  sh.counters.text_in.fetch_add(1, std::memory_order_relaxed);
  on_server_text(l, u, {reinterpret_cast<const char*>(payload.data()), payload.size()});
}

void Shard::Impl::on_server_text(const LinkPtr& l, SimUser& u, std::string_view text) {
  auto msg = protocol::parse_server_message(text);
  if (!msg) return report_error(u, "server message: " + msg.error().message);
  if (auto* w = std::get_if<protocol::Welcome>(&*msg)) {
    if (l->welcomed) return;
    u.id = w->id;
    sh.counters.tick_rate.store(w->tick_rate, std::memory_order_relaxed);
    on_welcomed(l, u);
  } else if (auto* e = std::get_if<protocol::ErrorMessage>(&*msg)) {
    if (!l->welcomed) {
      sh.counters.connect_failures.fetch_add(1);
      report_error(u, "hello refused: " + e->code + ": " + e->message);
      l->refused = true;
      l->stop_reading = true;
      if (!e->fatal) send_close(l, u, 1000);
      return;
    }
    // server_shutdown at the end of a run is the server's business, not an error of ours.
    if (e->code != "server_shutdown" || !sh.stopping) report_error(u, "error " + e->code + ": " + e->message);
  } else if (auto* r = std::get_if<protocol::Redirect>(&*msg)) {
    std::string error;
    l->redirect = parse_ws_url(r->url, error);
    if (!l->redirect) report_error(u, "redirect refused: " + error);
    // The pacer drops us; we close and read until the close comes back.
    if (l->stop == StopReason::none) l->stop = StopReason::redirect;
    send_close(l, u, 1000);
  }
}

// A snapshot: its layout checked and this user's ack found without decoding it (one in
// kFullDecodeEvery is decoded in full as well, so the decoder runs on real traffic too).
void Shard::Impl::on_snapshot(SimUser& u, std::span<const uint8_t> b, int64_t now_ns) {
  if (sh.options.mode == SimMode::echo) return on_echo_reply(u, b, now_ns);
  const protocol::SnapshotSummary s = protocol::scan_snapshot(b, u.id);
  if (s.problem) {
    sh.counters.errors.fetch_add(1, std::memory_order_relaxed);
    sh.problems.add(protocol::to_error(s.problem).message);
    return;
  }
  if ((s.tick + u.index) % kFullDecodeEvery == 0) {
    if (auto r = protocol::decode_snapshot(b, scratch); !r) {
      sh.counters.errors.fetch_add(1, std::memory_order_relaxed);
      sh.problems.add("snapshot scans but does not decode: " + r.error().message);
      return;
    }
  }
  count_snapshot(u, s.tick, now_ns);
  if (s.voice_records) on_voice(u, b, s, now_ns);
  if (!s.self_ack) {
    sh.counters.missing_self.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  on_ack(u, *s.self_ack, now_ns);
}

// The voice a listener heard: counted, its own (never sent by a correct server) reported, and
// each record's journey timed from its capture_ms (the simulator's clock in ms: within a run it
// does not wrap).
void Shard::Impl::on_voice(SimUser& u, std::span<const uint8_t> b, const protocol::SnapshotSummary& s, int64_t now_ns) {
  voice_heard += s.voice_records;
  voice_heard_bytes += s.voice_bytes;
  if (s.own_voice_records) {
    sh.counters.voice_heard_own.fetch_add(s.own_voice_records, std::memory_order_relaxed);
    report_error(u, "heard its own voice");
  }
  if (!sh.in_window(now_ns)) return;
  protocol::SnapshotHeader header;
  (void)protocol::walk_snapshot(
      b, header, [](const protocol::SnapshotEntryView&) {},
      [&](const protocol::VoiceRecordView& r) {
        const int64_t sent_ns = static_cast<int64_t>(r.capture_ms()) * 1'000'000;
        if (sent_ns <= now_ns) sh.voice_latency.record(now_ns - sent_ns);
      });
}

// The floor's reply (tests/load/echo_floor.cpp) carries the pose's header back: seq at bytes 2..3.
void Shard::Impl::on_echo_reply(SimUser& u, std::span<const uint8_t> b, int64_t now_ns) {
  if (b.size() < 4) {
    sh.counters.errors.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  count_snapshot(u, 0, now_ns);
  on_ack(u, protocol::le::get_u16(b.data() + 2), now_ns);
}

void Shard::Impl::count_snapshot(SimUser& u, uint32_t tick, int64_t now_ns) {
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

// Latency: every pose this ack covers that was not covered before was answered now.
void Shard::Impl::on_ack(SimUser& u, uint16_t ack, int64_t now_ns) {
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

}  // namespace embody::sim
