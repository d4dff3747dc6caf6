// walk_snapshot and scan_snapshot against decode_snapshot: on the golden vectors and on frames
// damaged every way the layout can be (cut at every length, a byte added, each header and
// bone_count byte changed), the scanner accepts exactly the frames that decode, with the same
// error, and finds the same ids and acks.
#include <embody/protocol/snapshot_scan.hpp>

#include <gtest/gtest.h>

#include <fstream>

#include "alloc_counter.hpp"
#include "golden_json.hpp"
#include "golden_vectors.hpp"
#include "test_paths.hpp"

namespace embody::protocol {
namespace {

using golden::json;

using golden::vectors;

struct Scanned {
  SnapshotProblem problem;
  uint32_t tick = 0;
  std::vector<std::pair<uint32_t, uint16_t>> id_acks;
  std::vector<uint8_t> bone_counts;
};

Scanned scan_all(std::span<const uint8_t> frame) {
  Scanned out;
  SnapshotHeader header;
  out.problem = walk_snapshot(frame, header, [&](const SnapshotEntryView& e) {
    EXPECT_EQ(e.index(), out.id_acks.size());
    EXPECT_EQ(e.size(), snapshot_entry_size(e.bone_count(), e.extended()));
    out.id_acks.emplace_back(e.id(), e.ack_seq());
    out.bone_counts.push_back(e.bone_count());
  });
  // Entries are handed out only while the frame is valid; all of them when it is.
  if (!out.problem) {
    EXPECT_EQ(out.id_acks.size(), header.count);
  }
  out.tick = header.tick;
  return out;
}

// The scanner and the decoder agree on `frame`: both accept it with the same entries, or both
// reject it with the same code and message.
void expect_agree(std::span<const uint8_t> frame) {
  const Scanned s = scan_all(frame);
  auto d = decode_snapshot(frame);
  ASSERT_EQ(bool(d), !s.problem) << (d ? to_error(s.problem).message : d.error().message);
  if (!d) {
    const Error e = to_error(s.problem);
    EXPECT_EQ(e.code, d.error().code);
    EXPECT_EQ(e.message, d.error().message);
    EXPECT_FALSE(scan_snapshot(frame, 0).problem.fault == SnapshotFault::none);
    return;
  }
  EXPECT_EQ(s.tick, d->tick);
  ASSERT_EQ(s.id_acks.size(), d->entries.size());
  for (size_t i = 0; i < d->entries.size(); ++i) {
    EXPECT_EQ(s.id_acks[i].first, d->entries[i].id);
    EXPECT_EQ(s.id_acks[i].second, d->entries[i].ack_seq);
    EXPECT_EQ(s.bone_counts[i], d->entries[i].bone_count);
    const SnapshotSummary sum = scan_snapshot(frame, d->entries[i].id);
    EXPECT_FALSE(sum.problem);
    EXPECT_EQ(sum.tick, d->tick);
    EXPECT_EQ(sum.count, d->entries.size());
    ASSERT_TRUE(sum.self_ack);
    // The first entry with that id (ids are unique in a real room; the vectors' are too).
    EXPECT_EQ(*sum.self_ack, d->entries[i].ack_seq);
  }
}

std::vector<std::vector<uint8_t>> golden_frames(const char* section) {
  std::vector<std::vector<uint8_t>> out;
  for (const auto& v : vectors()[section]) out.push_back(golden::from_hex(v["hex"]));
  return out;
}

TEST(SnapshotScan, AcceptsTheGoldenSnapshotsLikeTheDecoder) {
  const auto frames = golden_frames("snapshots");
  ASSERT_FALSE(frames.empty());
  for (const auto& f : frames) {
    SCOPED_TRACE(golden::to_hex(f));
    EXPECT_EQ(scan_snapshot(f, 0).count, decode_snapshot(f)->entries.size());
    expect_agree(f);
  }
}

TEST(SnapshotScan, RejectsTheGoldenBadSnapshotsWithTheirRecordedError) {
  for (const auto& v : vectors()["bad_snapshots"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const auto frame = golden::from_hex(v["hex"]);
    const SnapshotSummary s = scan_snapshot(frame, 1);
    ASSERT_TRUE(s.problem);
    const Error e = to_error(s.problem);
    EXPECT_EQ(wire_code(e.code), v["code"].get<std::string>());
    EXPECT_EQ(e.message, v["message"].get<std::string>());
    expect_agree(frame);
  }
}

TEST(SnapshotScan, AgreesWithTheDecoderOnEveryCutAndAddedByte) {
  for (const auto& f : golden_frames("snapshots")) {
    for (size_t n = 0; n <= f.size(); ++n) {
      SCOPED_TRACE("cut to " + std::to_string(n) + " of " + std::to_string(f.size()));
      expect_agree(std::span(f).first(n));
    }
    auto longer = f;
    longer.push_back(0);
    expect_agree(longer);
  }
}

TEST(SnapshotScan, AgreesWithTheDecoderOnChangedHeaderAndBoneCountBytes) {
  for (const auto& f : golden_frames("snapshots")) {
    // Every header byte but the tick's (any tick is valid), and each entry's bone_count and flags
    // (whose bit 3 says whether the 36-byte extension follows).
    std::vector<size_t> places = {snapshot_header_offset::kind, snapshot_header_offset::reserved,
                                  snapshot_header_offset::avatar_count,
                                  snapshot_header_offset::avatar_count + 1};
    SnapshotHeader header;
    walk_snapshot(f, header, [&](const SnapshotEntryView& e) {
      const size_t at = static_cast<size_t>(e.data() - f.data());
      places.push_back(at + snapshot_entry_offset::bone_count);
      places.push_back(at + snapshot_entry_offset::flags);
    });
    for (size_t at : places) {
      for (int value : {0, 1, 2, 3, 15, 20, 21, 22, 255}) {
        auto g = f;
        g[at] = static_cast<uint8_t>(value);
        SCOPED_TRACE("byte " + std::to_string(at) + " = " + std::to_string(value));
        expect_agree(g);
      }
    }
  }
}

TEST(SnapshotScan, FindsNoSelfEntryForAnUnknownId) {
  for (const auto& f : golden_frames("snapshots")) {
    const auto d = decode_snapshot(f);
    ASSERT_TRUE(d);
    uint32_t absent = 1;
    for (const auto& e : d->entries) absent = std::max(absent, e.id + 1);
    const SnapshotSummary s = scan_snapshot(f, absent);
    EXPECT_FALSE(s.problem);
    EXPECT_FALSE(s.self_ack);
  }
}

TEST(SnapshotScan, AllocatesNothing) {
  const auto frames = golden_frames("snapshots");
  const auto bad = golden_frames("bad_snapshots");
  size_t valid = 0;
  test::AllocationScope scope;
  for (const auto* set : {&frames, &bad})
    for (const auto& f : *set) valid += !scan_snapshot(f, 1).problem;
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(valid, frames.size());
}

}  // namespace
}  // namespace embody::protocol
