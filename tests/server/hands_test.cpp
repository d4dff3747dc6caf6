// The "hands" extension (PROTOCOL.md 4.4) against a real embody-server over real sockets: the
// fingers a client sends reach the others that asked for them, old clients keep their plain
// snapshots, hands without tracking come from the buttons, bad blocks get their errors, and
// hello.features / welcome.features.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include <embody/ik/solver.hpp>
#include <embody/protocol/hands_block.hpp>
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include <embody/protocol/snapshot_scan.hpp>
#include "client_helpers.hpp"
#include "server_process.hpp"
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
namespace p = protocol;

// A pinch: thumb and index of both hands curled toward each other, from hand tracking.
p::HandsBlock pinch() {
  p::HandsBlock h;
  h.flags = p::hand_left_tracked | p::hand_right_tracked;
  h.left = {{{160, 100, 35}, {180, 130, -10}, {40, 30, 0}, {35, 25, -15}, {30, 20, -30}}};
  h.right = {{{150, 95, 30}, {175, 125, -5}, {45, 35, 2}, {40, 30, -12}, {25, 15, -127}}};
  return h;
}

p::PoseFrame pose(uint16_t seq, p::Buttons buttons = {}) {
  p::PoseFrame f = standing_pose(seq);
  f.buttons = buttons;
  return f;
}

std::vector<uint8_t> frame_with_hands(uint16_t seq, const p::HandsBlock& hands, p::Buttons buttons = {}) {
  p::PoseFrame f = pose(seq, buttons);
  f.hands = hands;
  const auto b = p::encode_pose_with_hands(f);
  return {b.begin(), b.end()};
}

// The next snapshot of `c` (raw bytes), or empty.
std::vector<uint8_t> next_frame(WsClient& c, std::chrono::milliseconds within = 2s) {
  auto m = c.read_until([](const WsMessage& m) { return m.binary; }, within);
  if (!m) return {};
  return {m->bytes().begin(), m->bytes().end()};
}

// The entry of `id` in the first snapshot of `c` where it acknowledges `seq`; none within 5 s.
std::optional<p::SnapshotEntry> entry_acking(WsClient& c, uint32_t id, uint16_t seq) {
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto bytes = next_frame(c);
    auto s = p::decode_snapshot(bytes);
    if (!s) continue;
    for (const auto& e : s->entries)
      if (e.id == id && e.ack_seq == seq) return e;
  }
  return std::nullopt;
}

// Sends frames first..last 10 ms apart, each made by `make(seq)`.
template <class Make>
void send_frames(WsClient& c, uint16_t first, uint16_t last, Make make) {
  for (uint16_t seq = first; seq <= last; ++seq) {
    c.send_binary(make(seq));
    std::this_thread::sleep_for(10ms);
  }
}

// The snapshot layout of protocol v1 before the extension, as an old client checks it: entries
// of exactly 44 + 4 x bone_count bytes whose flags have no bit above 2, filling the frame.
// Returns each entry's bytes by id; empty when the frame is not valid to such a client.
std::map<uint32_t, std::vector<uint8_t>> old_client_entries(const std::vector<uint8_t>& f) {
  std::map<uint32_t, std::vector<uint8_t>> out;
  if (f.size() < 8 || f[0] != 2 || f[1] != 0) return {};
  const size_t count = f[2] | (f[3] << 8);
  size_t at = 8;
  for (size_t i = 0; i < count; ++i) {
    if (f.size() - at < 44) return {};
    const size_t bones = f[at + 6];
    if (bones > 21 || (f[at + 7] & ~0x07) || f.size() - at < 44 + 4 * bones) return {};
    const uint32_t id = f[at] | (f[at + 1] << 8) | (f[at + 2] << 16) | (uint32_t(f[at + 3]) << 24);
    out[id].assign(f.begin() + at, f.begin() + at + 44 + 4 * bones);
    at += 44 + 4 * bones;
  }
  if (at != f.size()) return {};
  return out;
}

class HandsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = new ServerProcess(); }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  uint16_t port() const { return server_->port(); }
  static ServerProcess* server_;
};
ServerProcess* HandsTest::server_ = nullptr;

// (a) A's tracked fingers reach B exactly; the arm stretch is the solver's, within its bounds.
TEST_F(HandsTest, TrackedFingersAreRelayedToHandsClients) {
  WsClient a, b;
  const uint32_t ida = join_with(a, port(), "a", "relay", json::array({"hands"}))["id"];
  join_with(b, port(), "b", "relay", json::array({"hands"}));
  send_frames(a, 1, 30, [](uint16_t seq) { return frame_with_hands(seq, pinch(), {0, 255, 0, 255}); });
  auto e = entry_acking(b, ida, 30);
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->extended());
  EXPECT_EQ(e->hands.flags, p::hand_left_tracked | p::hand_right_tracked);
  EXPECT_EQ(e->hands.version, 1);
  EXPECT_EQ(e->hands.left, pinch().left);   // relayed as sent, not derived from the triggers
  EXPECT_EQ(e->hands.right, pinch().right);
  for (float s : e->arm_stretch) {
    EXPECT_GE(s, kArmStretchMin);
    EXPECT_LE(s, kArmStretchMax);
  }
  // Every entry of every snapshot B gets is extended: 44 + 4n + 36 bytes.
  const auto bytes = next_frame(b);
  size_t entries = 0;
  p::SnapshotHeader header;
  EXPECT_FALSE(p::walk_snapshot(bytes, header, [&](const p::SnapshotEntryView& v) {
    EXPECT_TRUE(v.extended());
    EXPECT_EQ(v.size(), 44u + 4 * v.bone_count() + 36);
    ++entries;
  }));
  EXPECT_EQ(entries, 2u);
}

// (b) An old client in the same room gets the plain layout, with the same bones as B sees.
TEST_F(HandsTest, OldClientsKeepThePlainLayoutWithTheSameBones) {
  WsClient a, b, c;
  const uint32_t ida = join_with(a, port(), "a", "mixed", json::array({"hands"}))["id"];
  join_with(b, port(), "b", "mixed", json::array({"hands"}));
  const json wc = join_with(c, port(), "c", "mixed", nullptr);
  EXPECT_FALSE(wc.contains("features"));
  send_frames(a, 1, 20, [](uint16_t seq) { return frame_with_hands(seq, pinch()); });
  // C's old-style 96-byte frames are served as before.
  send_frames(c, 1, 5, [](uint16_t seq) {
    const auto f = p::encode_pose(pose(seq));
    return std::vector<uint8_t>(f.begin(), f.end());
  });
  ASSERT_TRUE(entry_acking(b, ida, 20));
  ASSERT_TRUE(entry_acking(c, ida, 20));
  // Snapshots of the same ticks, from both: A's entry is the same but for the extension.
  std::map<uint32_t, std::vector<uint8_t>> b_frames;
  for (int i = 0; i < 30; ++i) {
    auto f = next_frame(b);
    ASSERT_FALSE(f.empty());
    b_frames[p::scan_snapshot(f, 0).tick] = f;
  }
  size_t compared = 0;
  for (int i = 0; i < 60 && compared < 5; ++i) {
    const auto f = next_frame(c);
    ASSERT_FALSE(f.empty());
    const auto old = old_client_entries(f);
    ASSERT_EQ(old.size(), 3u) << "an old client could not read its snapshot";
    auto d = p::decode_snapshot(f);
    ASSERT_TRUE(d);
    for (const auto& e : d->entries) EXPECT_FALSE(e.extended());
    auto it = b_frames.find(d->tick);
    if (it == b_frames.end()) continue;
    auto bd = p::decode_snapshot(it->second);
    ASSERT_TRUE(bd);
    for (const auto& be : bd->entries) {
      ASSERT_TRUE(be.extended());
      const auto& plain = old.at(be.id);
      // The bytes B got for this entry, up to its buttons, with bit 3 cleared: C's entry exactly.
      std::vector<uint8_t> bb;
      p::SnapshotHeader h;
      p::walk_snapshot(it->second, h, [&](const p::SnapshotEntryView& v) {
        if (v.id() == be.id) bb.assign(v.data(), v.data() + p::snapshot_entry_size(v.bone_count()));
      });
      ASSERT_EQ(bb.size(), plain.size());
      bb[p::snapshot_entry_offset::flags] &= ~p::entry_extended;
      EXPECT_EQ(bb, plain) << "entry " << be.id << " at tick " << d->tick;
    }
    ++compared;
  }
  EXPECT_GE(compared, 1u) << "no tick seen by both B and C";
}

// (c) A sends no hands block (or tracks one hand only): the others come from A's buttons.
TEST_F(HandsTest, HandsWithoutTrackingAreDerivedFromTheButtons) {
  WsClient a, b;
  const uint32_t ida = join_with(a, port(), "a", "derive", nullptr)["id"];  // A need not ask
  join_with(b, port(), "b", "derive", json::array({"hands"}));
  const p::Buttons buttons{201, 60, 0, 255};
  send_frames(a, 1, 20, [&](uint16_t seq) {
    const auto f = p::encode_pose(pose(seq, buttons));
    return std::vector<uint8_t>(f.begin(), f.end());
  });
  auto e = entry_acking(b, ida, 20);
  ASSERT_TRUE(e);
  ASSERT_TRUE(e->extended());
  EXPECT_EQ(e->hands.flags, 0);
  using F = p::FingerCurl;
  EXPECT_EQ(e->hands.left, (p::HandCurls{F{100, 100, 0}, F{60, 60, 0}, F{201, 201, 0}, F{201, 201, 0}, F{201, 201, 0}}));
  EXPECT_EQ(e->hands.right, (p::HandCurls{F{127, 127, 0}, F{255, 255, 0}, F{0, 0, 0}, F{0, 0, 0}, F{0, 0, 0}}));
  // The left hand tracked, the right not: the left relayed, the right still derived.
  p::HandsBlock half = pinch();
  half.flags = p::hand_left_tracked;
  send_frames(a, 21, 30, [&](uint16_t seq) { return frame_with_hands(seq, half, buttons); });
  e = entry_acking(b, ida, 30);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->hands.flags, p::hand_left_tracked);
  EXPECT_EQ(e->hands.left, pinch().left);
  EXPECT_EQ(e->hands.right, p::curls_from_buttons(0, 255));
}

json next_error(WsClient& c) {
  auto e = c.read_type("error", 3s);
  return e ? json::parse(*e) : json();
}

// (d) Bad hands blocks: non-fatal ones keep the session; size errors close it; others are served.
TEST_F(HandsTest, BadHandsBlocksGetTheirErrors) {
  WsClient a, b;
  const uint32_t ida = join_with(a, port(), "a", "bad", json::array({"hands"}))["id"];
  const uint32_t idb = join_with(b, port(), "b", "bad", json::array({"hands"}))["id"];
  auto version2 = frame_with_hands(1, pinch());
  version2[p::kPoseFrameSize + p::hands_offset::version] = 2;
  a.send_binary(version2);
  json e = next_error(a);
  EXPECT_EQ(e["code"], "pose_invalid");
  EXPECT_EQ(e["message"], "pose.hands.version: 2, expected 1");
  EXPECT_EQ(e["fatal"], false);
  auto reserved = frame_with_hands(2, pinch());
  reserved[p::kPoseFrameSize + p::hands_offset::flags] = 0x84;
  a.send_binary(reserved);
  e = next_error(a);
  EXPECT_EQ(e["message"], "pose.hands.flags: reserved bits set");
  EXPECT_EQ(e["fatal"], false);
  // Still in the room: a good frame is solved, and the dropped ones never were.
  a.send_binary(frame_with_hands(3, pinch()));
  auto ok = entry_acking(b, ida, 3);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->hands.left, pinch().left);

  for (int extra : {-1, +1}) {
    SCOPED_TRACE(extra);
    WsClient c;
    join_with(c, port(), "c", "bad", nullptr);
    auto f = frame_with_hands(1, pinch());
    f.resize(f.size() + extra);
    c.send_binary(f);
    e = next_error(c);
    EXPECT_EQ(e["code"], "bad_frame_size");
    EXPECT_EQ(e["message"], "pose: " + std::to_string(f.size()) + " bytes, expected 128 (hands block flagged)");
    EXPECT_EQ(e["fatal"], true);
    EXPECT_TRUE(c.read_until([](const WsMessage&) { return false; }, 2s) == std::nullopt);
    EXPECT_TRUE(c.closed());
    EXPECT_EQ(c.close_code(), 1002);
  }
  // The server serves the others on: B still gets snapshots, with A in them.
  b.send_binary(frame_with_hands(1, pinch()));
  ASSERT_TRUE(entry_acking(b, idb, 1));
}

// (e) welcome.features echoes what the server accepted; bad features are bad_field.
TEST_F(HandsTest, WelcomeFeaturesAndBadFeatures) {
  WsClient a;
  json w = join_with(a, port(), "a", "feat", json::array({"future_thing", "hands", "x_1"}));
  EXPECT_EQ(w["features"], json::array({"hands"}));
  // Features belong to the session: a join to another room keeps them.
  a.send_text(R"({"type":"join","room":"feat2"})");
  auto again = a.read_type("welcome", 5s);
  ASSERT_TRUE(again);
  EXPECT_EQ(json::parse(*again)["features"], json::array({"hands"}));
  const auto f = next_frame(a);
  auto s = p::decode_snapshot(f);
  ASSERT_TRUE(s);
  ASSERT_EQ(s->entries.size(), 1u);
  EXPECT_TRUE(s->entries[0].extended());

  WsClient unknown;
  w = join_with(unknown, port(), "u", "feat", json::array({"teleport"}));
  EXPECT_FALSE(w.contains("features"));

  const std::pair<json, std::string> bad[] = {
      {"hands", "hello.features: expected an array"},
      {json::array({"hands", "ok", "Hands"}), "hello.features[2]: characters outside [a-z0-9_]"},
      {json::array({"a", "b", "c", "d", "e", "f", "g", "h", "i"}), "hello.features: more than 8 entries"},
  };
  for (const auto& [features, message] : bad) {
    WsClient c;
    c.connect(port());
    c.send_text(hello_with("c", "feat", features));
    json e = next_error(c);
    EXPECT_EQ(e["code"], "bad_field");
    EXPECT_EQ(e["message"], message);
    EXPECT_EQ(e["fatal"], false);
    // Not fatal: a corrected hello is welcomed.
    c.send_text(hello_with("c", "feat", json::array({"hands"})));
    auto ok = c.read_type("welcome", 5s);
    ASSERT_TRUE(ok) << message;
    EXPECT_EQ(json::parse(*ok)["features"], json::array({"hands"}));
  }
}

}  // namespace
}  // namespace embody::test
