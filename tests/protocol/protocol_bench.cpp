// The protocol's hot paths: the server encodes one snapshot per room per tick and decodes every
// pose frame it receives; clients decode every snapshot, the simulator scans every one.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include <embody/protocol/message_parse.hpp>
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/quat_pack.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include <embody/protocol/snapshot_scan.hpp>

namespace embody::protocol {
namespace {

constexpr size_t kAvatars = 25;
constexpr size_t kBones = 21;

Quat rot(double a, double b) {
  const double n = std::sqrt(a * a + b * b + 1.0);
  const double s = std::sin(0.3 * a + b) / n, c = std::cos(0.3 * a + b);
  return {float(a * s), float(b * s), float(s), float(c)};
}

std::vector<SnapshotEntry> room() {
  std::vector<SnapshotEntry> entries(kAvatars);
  for (size_t u = 0; u < kAvatars; ++u) {
    SnapshotEntry& e = entries[u];
    e.id = uint32_t(u + 1);
    e.ack_seq = uint16_t(u * 7);
    e.flags = entry_head_tracked | entry_left_tracked | entry_right_tracked;
    e.root_position = {float(u), 0, float(u) * 0.5f};
    e.root_rotation = rot(u, 0.1);
    e.hips_translation = {0, 0.95f, 0};
    e.bone_count = kBones;
    for (size_t b = 0; b < kBones; ++b) e.bones[b] = rot(double(b) / 10, double(u) / 25);
  }
  return entries;
}

void BM_SnapshotEncode25x21(benchmark::State& state) {
  const auto entries = room();
  std::vector<uint8_t> buffer(snapshot_capacity(kAvatars));
  SnapshotWriter w(buffer);
  uint32_t tick = 0;
  for (auto _ : state) {
    if (!w.begin(tick++, entries.size())) state.SkipWithError("begin");
    for (const auto& e : entries)
      if (!w.add(e)) state.SkipWithError("add");
    auto bytes = w.finish();
    benchmark::DoNotOptimize(bytes);
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(snapshot_capacity(kAvatars)));
}
BENCHMARK(BM_SnapshotEncode25x21);

std::vector<uint8_t> encoded_room() {
  const auto entries = room();
  std::vector<uint8_t> buffer(snapshot_capacity(kAvatars));
  SnapshotWriter w(buffer);
  (void)w.begin(1, entries.size());
  for (const auto& e : entries) (void)w.add(e);
  auto bytes = w.finish();
  return {bytes->begin(), bytes->end()};
}

void BM_SnapshotDecode25x21(benchmark::State& state) {
  const auto bytes = encoded_room();
  Snapshot s;
  for (auto _ : state) {
    auto r = decode_snapshot(bytes, s);
    if (!r) state.SkipWithError("decode");
    benchmark::DoNotOptimize(s.entries.data());
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(bytes.size()));
}
BENCHMARK(BM_SnapshotDecode25x21);

// What the simulator does with every snapshot: the layout checked, its own ack found.
void BM_SnapshotScan25x21(benchmark::State& state) {
  const auto bytes = encoded_room();
  uint32_t self = 0;
  for (auto _ : state) {
    auto s = scan_snapshot(bytes, self++ % kAvatars + 1);
    if (s.problem) state.SkipWithError("scan");
    benchmark::DoNotOptimize(s.self_ack);
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(bytes.size()));
}
BENCHMARK(BM_SnapshotScan25x21);

void BM_PoseDecode(benchmark::State& state) {
  PoseFrame p;
  p.flags = pose_head_valid | pose_left_valid | pose_right_valid;
  p.head = {{0, 1.6f, 0}, rot(0.1, 0.2)};
  p.left = {{-0.3f, 1.1f, -0.3f}, rot(0.3, 0.1)};
  p.right = {{0.3f, 1.1f, -0.3f}, rot(-0.2, 0.4)};
  const auto bytes = encode_pose(p);
  for (auto _ : state) {
    auto r = decode_pose(bytes);
    if (!r) state.SkipWithError("decode");
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_PoseDecode);

void BM_PoseEncode(benchmark::State& state) {
  PoseFrame p;
  p.flags = pose_head_valid;
  p.head = {{0, 1.6f, 0}, rot(0.1, 0.2)};
  std::array<uint8_t, kPoseFrameSize> out;
  for (auto _ : state) {
    encode_pose(p, out);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_PoseEncode);

void BM_PackQuat(benchmark::State& state) {
  Quat q = rot(0.4, -0.7);
  for (auto _ : state) {
    benchmark::DoNotOptimize(pack_quat(q));
    q.x += 1e-7f;
  }
}
BENCHMARK(BM_PackQuat);

void BM_ParseHello(benchmark::State& state) {
  const std::string text =
      R"({"type":"hello","protocol":1,"name":"Ada","room":"lobby","avatar":"sample-robot","height":1.7})";
  for (auto _ : state) {
    auto r = parse_client_message(text);
    if (!r) state.SkipWithError("parse");
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_ParseHello);

}  // namespace
}  // namespace embody::protocol

BENCHMARK_MAIN();
