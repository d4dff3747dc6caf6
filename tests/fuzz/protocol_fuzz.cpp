// Fuzz target for every decoder of the protocol: pose frames, snapshots (with voice records),
// voice frames, client and server
// control messages. Built as a libFuzzer target with clang (protocol_fuzz), and run by
// protocol_fuzz_smoke on mutated golden vectors under any compiler (a ctest test).
//
// Beyond "does not crash", it checks what a decoder promises: a pose that decodes is finite,
// normalised and re-encodes to a frame that decodes to the same values; a snapshot that decodes
// re-encodes to its exact size; a client message that parses re-encodes to text that parses to
// the same message.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include <embody/protocol/message_json.hpp>
#include <embody/protocol/message_parse.hpp>
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/quat_pack.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include <embody/protocol/voice_frame.hpp>

namespace {

using namespace embody::protocol;

void check(bool ok) {
  if (!ok) std::abort();
}

bool near(float a, float b) { return std::fabs(a - b) <= 1e-6f; }

void check_tracked(const DevicePose& a, const DevicePose& b) {
  check(a.position == b.position);
  check(near(a.rotation.x, b.rotation.x) && near(a.rotation.y, b.rotation.y) &&
        near(a.rotation.z, b.rotation.z) && near(a.rotation.w, b.rotation.w));
}

void fuzz_pose(std::span<const uint8_t> bytes) {
  auto p = decode_pose(bytes);
  if (!p) return;
  for (const DevicePose* t : {&p->head, &p->left, &p->right}) {
    const Quat& q = t->rotation;
    const double n =
        std::sqrt(double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z + double(q.w) * q.w);
    check(std::fabs(n - 1.0) < 1e-6);
    check(std::isfinite(t->position.x) && std::isfinite(t->position.y) &&
          std::isfinite(t->position.z));
  }
  // A frame with a hands block re-encodes with it (128 bytes), one without as 96.
  auto again = p->hands ? decode_pose(encode_pose_with_hands(*p)) : decode_pose(encode_pose(*p));
  check(bool(again));
  check(again->flags == p->flags && again->seq == p->seq &&
        again->client_time_ms == p->client_time_ms && again->buttons == p->buttons);
  check(again->hands == p->hands);
  check_tracked(again->head, p->head);
  check_tracked(again->left, p->left);
  check_tracked(again->right, p->right);
}

void fuzz_snapshot(std::span<const uint8_t> bytes) {
  auto s = decode_snapshot(bytes);
  if (!s) return;
  std::vector<uint8_t> buffer(bytes.size());
  SnapshotWriter w(buffer);
  check(bool(w.begin(s->tick, s->entries.size())));
  for (const auto& e : s->entries) check(bool(w.add(e)));
  auto out = w.finish();
  check(bool(out));
  // With the voice flag, the records follow the entries: written back, the frame is whole again.
  const bool voice = bytes[snapshot_header_offset::reserved] & kSnapshotVoiceFlag;
  const std::vector<uint8_t> whole = voice ? with_voice_records(*out, s->voice) : std::vector<uint8_t>(out->begin(), out->end());
  check(whole.size() == bytes.size());
  auto again = decode_snapshot(whole);
  check(again && again->entries.size() == s->entries.size() && again->voice == s->voice);
}

void fuzz_voice(std::span<const uint8_t> bytes) {
  auto v = decode_voice(bytes);
  if (!v) return;
  check(!v->payload.empty() && v->payload.size() <= kMaxVoicePayload && v->flags == 0);
  const auto out = encode_voice(*v);
  check(out.size() == bytes.size() && std::equal(out.begin(), out.end(), bytes.begin()));
}

void fuzz_client_text(std::string_view text) {
  auto m = parse_client_message(text);
  if (!m) {
    check(!m.error().message.empty());
    return;
  }
  const std::string out = to_json(*m);
  auto again = parse_client_message(out);
  check(again && *again == *m);
}

void fuzz_server_text(std::string_view text) {
  auto m = parse_server_message(text);
  if (!m) return;
  auto again = parse_server_message(to_json(*m));
  check(again && *again == *m);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  fuzz_pose(bytes);
  fuzz_snapshot(bytes);
  fuzz_voice(bytes);
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  fuzz_client_text(text);
  fuzz_server_text(text);
  return 0;
}
