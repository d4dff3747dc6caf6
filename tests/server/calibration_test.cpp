// Calibration against a real embody-server over real sockets: a client that never says its height
// is measured from its first seconds of tracking (the avatar's scale follows the headset's height),
// its arm span from a T; one that said its height keeps it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <thread>

#include <embody/ik/solver.hpp>
#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include "server_process.hpp"
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
namespace p = protocol;

// A user standing with its eyes at `eye` metres, holding a T (wrists `spread` apart).
p::PoseFrame t_pose(uint16_t seq, float eye, float spread) {
  p::PoseFrame f = standing_pose(seq);
  f.head.position = {0.0f, eye, 0.0f};
  f.left.position = {-0.5f * spread, eye - 0.2f, 0.0f};
  f.right.position = {0.5f * spread, eye - 0.2f, 0.0f};
  return f;
}

uint32_t join(WsClient& c, uint16_t port, const std::string& name, const std::string& room, std::optional<double> height) {
  c.connect(port);
  json h = json::parse(hello(name, room));
  h["features"] = json::array({"hands"});
  if (height) h["height"] = *height;
  c.send_text(h.dump());
  auto w = c.read_type("welcome", 5s);
  if (!w) throw std::runtime_error("no welcome for " + name);
  return json::parse(*w)["id"];
}

// Sends `c` a T pose and reads back one message: the entries of the snapshot it was (none when it
// was no snapshot). Snapshots come 72 a second, so this paces a loop. The wait is long: a read
// that times out cancels the socket, and Beast fails the stream for good (on a loaded machine a
// 20 ms wait timed out and the next send threw "Operation canceled").
std::vector<p::SnapshotEntry> pose_and_read(WsClient& c, uint16_t seq, float eye, float spread) {
  c.send_binary(p::encode_pose(t_pose(seq, eye, spread)));
  auto m = c.read(1s);
  if (!m || !m->binary) return {};
  auto snapshot = p::decode_snapshot(m->bytes());
  return snapshot ? snapshot->entries : std::vector<p::SnapshotEntry>{};
}

class CalibrationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = new ServerProcess(); }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  static ServerProcess* server_;
};
ServerProcess* CalibrationTest::server_ = nullptr;

TEST_F(CalibrationTest, AUserWhoSaysNothingIsMeasuredOneWhoSaidItsHeightKeepsIt) {
  WsClient quiet, told;
  const uint32_t q = join(quiet, server_->port(), "quiet", "calibration", std::nullopt);
  const uint32_t t = join(told, server_->port(), "told", "calibration", 1.6);
  const float eye = 1.75f, spread = 1.45f;
  std::optional<p::SnapshotEntry> q_first, t_first, q_last, t_last;
  // A little over 3 s of poses, paced by the snapshots read back (72 a second) from both clients.
  for (uint16_t seq = 1; seq <= 240; ++seq) {
    (void)pose_and_read(told, seq, eye, spread);
    for (const auto& e : pose_and_read(quiet, seq, eye, spread)) {
      if (e.ack_seq == 0 || (e.id != q && e.id != t)) continue;
      auto& first = e.id == q ? q_first : t_first;
      auto& last = e.id == q ? q_last : t_last;
      if (!first) first = e;
      last = e;
    }
  }
  ASSERT_TRUE(q_first && t_first && q_last && t_last);
  ASSERT_GT(q_last->ack_seq, 200);
  // The quiet user starts at the default height (1.7 m) and ends at the measured one.
  EXPECT_NEAR(q_last->scale / q_first->scale, eye / (1.7f * kEyeHeightRatio), 0.01f);
  // The one that said 1.6 m keeps it: its scale does not move.
  EXPECT_NEAR(t_last->scale / t_first->scale, 1.0f, 1e-4f);
  EXPECT_NEAR(t_first->scale / q_first->scale, 1.6f / 1.7f, 1e-3f);
  for (float s : q_last->arm_stretch) {
    EXPECT_GE(s, kArmStretchMin);
    EXPECT_LE(s, kArmStretchMax);
  }
}

// What one room measured goes with the user into the next: its first snapshots there already
// have the measured height's scale, not the default's.
TEST_F(CalibrationTest, AMeasuredHeightGoesWithTheUserToTheNextRoom) {
  WsClient c;
  const uint32_t id = join(c, server_->port(), "mover", "calibration-a", std::nullopt);
  const float eye = 1.8f;
  std::optional<p::SnapshotEntry> first_a, last_a;
  for (uint16_t seq = 1; seq <= 220; ++seq)
    for (const auto& e : pose_and_read(c, seq, eye, 1.5f))
      if (e.id == id && e.ack_seq > 0) (first_a ? last_a : first_a) = e;
  ASSERT_TRUE(first_a && last_a);
  ASSERT_NEAR(last_a->scale / first_a->scale, eye / (1.7f * kEyeHeightRatio), 0.01f) << "measured in the first room";
  c.send_text(R"({"type":"join","room":"calibration-b"})");
  ASSERT_TRUE(c.read_type("welcome", 5s));
  std::optional<p::SnapshotEntry> first_b;
  for (uint16_t seq = 221; seq <= 260 && !first_b; ++seq)
    for (const auto& e : pose_and_read(c, seq, eye, 1.5f))
      if (e.id == id && e.ack_seq > 220) first_b = e;
  ASSERT_TRUE(first_b);
  EXPECT_NEAR(first_b->scale / last_a->scale, 1.0f, 1e-3f) << "the next room starts at the measured height";
}

}  // namespace
}  // namespace embody::test
