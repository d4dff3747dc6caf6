// The "voice" extension (PROTOCOL.md 4.5) against a real embody-server over real sockets: voice
// frames reach every other member of the speaker's room that asked for voice, byte for byte, in
// the tick's snapshot; never the speaker, never another room, never a client that did not ask;
// the limits hold with their error codes; a token can deny speaking.
#include <gtest/gtest.h>

#include <ctime>
#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include <embody/protocol/snapshot_frame.hpp>
#include <embody/protocol/voice_frame.hpp>
#include "client_helpers.hpp"
#include "server_process.hpp"
#include "session/jwt.hpp"
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
namespace p = protocol;

// A packet that says who sent it and which one it is, so that a relay that mixes them up shows.
std::vector<uint8_t> packet(uint32_t speaker, uint16_t seq, size_t size = 60) {
  std::vector<uint8_t> b(size);
  for (size_t i = 0; i < size; ++i) b[i] = static_cast<uint8_t>(speaker * 31 + seq * 7 + i);
  return b;
}

std::vector<uint8_t> voice_frame(uint32_t speaker, uint16_t seq, size_t size = 60) {
  const auto data = packet(speaker, seq, size);
  return p::encode_voice(p::VoiceFrame{0, seq, 1000u + seq * 20u, data});
}

// What one client heard over `within`: every voice record of every snapshot, and whether each
// snapshot decoded (bad_snapshots counts those that did not).
struct Heard {
  std::vector<p::VoiceRecord> records;
  size_t snapshots = 0, bad_snapshots = 0, voice_flagged = 0;
  std::vector<std::string> errors;  // codes of error messages
  std::set<uint16_t> seqs_of(uint32_t speaker) const {
    std::set<uint16_t> s;
    for (const auto& r : records)
      if (r.speaker == speaker) s.insert(r.seq);
    return s;
  }
};

Heard listen(WsClient& c, std::chrono::milliseconds within) {
  Heard h;
  const auto deadline = std::chrono::steady_clock::now() + within;
  while (std::chrono::steady_clock::now() < deadline) {
    auto m = c.read(50ms);
    if (!m) {
      if (c.closed()) break;
      continue;
    }
    if (!m->binary) {
      auto j = json::parse(m->data);
      if (j["type"] == "error") h.errors.push_back(j["code"]);
      continue;
    }
    ++h.snapshots;
    h.voice_flagged += m->data.size() > 1 && (static_cast<uint8_t>(m->data[1]) & p::kSnapshotVoiceFlag);
    auto s = p::decode_snapshot(m->bytes());
    if (!s) {
      ++h.bad_snapshots;
      continue;
    }
    h.records.insert(h.records.end(), s->voice.begin(), s->voice.end());
  }
  return h;
}

// Sends frames first..last of `speaker` 20 ms apart (a talker's pace).
void talk(WsClient& c, uint32_t speaker, uint16_t first, uint16_t last) {
  for (uint16_t seq = first; seq <= last; ++seq) {
    c.send_binary(voice_frame(speaker, seq));
    std::this_thread::sleep_for(20ms);
  }
}

class VoiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = new ServerProcess(); }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  uint16_t port() const { return server_->port(); }
  static ServerProcess* server_;
};
ServerProcess* VoiceTest::server_ = nullptr;

TEST_F(VoiceTest, TheWelcomeGrantsVoiceOnlyToThoseWhoAsk) {
  WsClient a, b;
  EXPECT_EQ(join_with(a, port(), "a", "grant", json::array({"voice"}))["features"], json::array({"voice"}));
  EXPECT_FALSE(join_with(b, port(), "b", "grant", json::array({"hands"}))["features"].dump().find("voice") !=
               std::string::npos);
}

// The issue's server test: every other member hears every frame exactly as sent; the speaker
// never hears itself; another room and a client without "voice" hear nothing (its snapshots keep
// the layout of v1).
TEST_F(VoiceTest, AudioReachesEveryOtherMemberButNeverTheSenderOrAnotherRoom) {
  WsClient a, b, c, other_room, old_client;
  const uint32_t ida = join_with(a, port(), "a", "talk", json::array({"voice"}))["id"];
  join_with(b, port(), "b", "talk", json::array({"voice"}));
  join_with(c, port(), "c", "talk", json::array({"voice", "hands"}));  // the extended snapshot too
  join_with(other_room, port(), "d", "elsewhere", json::array({"voice"}));
  join_with(old_client, port(), "e", "talk", json());
  const double relayed_before = metric(port(), "embody_voice_frames_relayed_total");

  // One thread per listener, reading while A talks (20 frames, 0.4 s) and for a moment after.
  Heard hb, hc, hd, he, ha;
  std::thread tb([&] { hb = listen(b, 1500ms); });
  std::thread tc([&] { hc = listen(c, 1500ms); });
  std::thread td([&] { hd = listen(other_room, 1500ms); });
  std::thread te([&] { he = listen(old_client, 1500ms); });
  std::thread ta([&] { ha = listen(a, 1500ms); });
  talk(a, ida, 1, 20);
  for (auto* t : {&tb, &tc, &td, &te, &ta}) t->join();

  std::set<uint16_t> all;
  for (uint16_t s = 1; s <= 20; ++s) all.insert(s);
  for (const Heard* h : {&hb, &hc}) {
    EXPECT_EQ(h->bad_snapshots, 0u);
    EXPECT_EQ(h->seqs_of(ida), all);
    for (const auto& r : h->records) {
      ASSERT_EQ(r.speaker, ida);
      EXPECT_EQ(r.data, packet(ida, r.seq));
      EXPECT_EQ(r.capture_ms, 1000u + r.seq * 20u);
    }
    EXPECT_EQ(h->records.size(), 20u);  // each frame once
  }
  EXPECT_GT(ha.snapshots, 20u);
  EXPECT_TRUE(ha.records.empty()) << "the speaker heard itself";
  EXPECT_EQ(ha.voice_flagged, 0u);  // nothing for it: its snapshots are plain
  EXPECT_TRUE(hd.records.empty()) << "another room heard it";
  EXPECT_GT(hd.snapshots, 20u);
  EXPECT_GT(he.snapshots, 20u);
  EXPECT_EQ(he.voice_flagged, 0u) << "a client that did not ask got voice";
  EXPECT_EQ(he.bad_snapshots, 0u);
  EXPECT_TRUE(eventually([&] { return metric(port(), "embody_voice_frames_relayed_total") >= relayed_before + 40; }, 2s));
}

// Two speakers at once: each hears the other and not itself, in both snapshot variants.
TEST_F(VoiceTest, TwoSpeakersHearEachOther) {
  WsClient a, b;
  const uint32_t ida = join_with(a, port(), "a", "duet", json::array({"voice", "hands"}))["id"];
  const uint32_t idb = join_with(b, port(), "b", "duet", json::array({"voice"}))["id"];
  Heard ha, hb;
  std::thread ra([&] { ha = listen(a, 1200ms); });
  std::thread rb([&] { hb = listen(b, 1200ms); });
  std::thread sa([&] { talk(a, ida, 100, 120); });
  talk(b, idb, 500, 520);
  sa.join();
  ra.join();
  rb.join();
  EXPECT_EQ(ha.seqs_of(idb).size(), 21u);
  EXPECT_TRUE(ha.seqs_of(ida).empty());
  EXPECT_EQ(hb.seqs_of(ida).size(), 21u);
  EXPECT_TRUE(hb.seqs_of(idb).empty());
  for (const auto& r : ha.records) EXPECT_EQ(r.data, packet(r.speaker, r.seq));
  for (const auto& r : hb.records) EXPECT_EQ(r.data, packet(r.speaker, r.seq));
}

// Bad frames get voice_invalid (not fatal: the session keeps talking), a flood gets voice_rate and
// no more than the rate is relayed, and a kind-3 frame without the feature is bad_frame_kind.
TEST_F(VoiceTest, TheLimitsHoldWithTheirErrorCodes) {
  WsClient a, b;
  const uint32_t ida = join_with(a, port(), "a", "limits", json::array({"voice"}))["id"];
  join_with(b, port(), "b", "limits", json::array({"voice"}));
  const double invalid_before = metric(port(), "embody_voice_frames_dropped_total{reason=\"invalid\"}");
  const double bytes_before = metric(port(), "embody_voice_bytes_dropped_total");

  const auto expect_error = [&](std::span<const uint8_t> frame, const std::string& code, const std::string& message) {
    a.send_binary(frame);
    auto e = a.read_type("error");
    ASSERT_TRUE(e) << message;
    const json j = json::parse(*e);
    EXPECT_EQ(j["code"], code);
    EXPECT_EQ(j["message"], message);
    EXPECT_EQ(j["fatal"], false);
  };
  expect_error(voice_frame(ida, 1, 505), "voice_invalid", "voice: 513 bytes, the limit is 512");
  expect_error(std::vector<uint8_t>{3, 0, 1, 0, 0, 0, 0, 0}, "voice_invalid", "voice: 8 bytes, expected 9..512");
  auto flagged = voice_frame(ida, 2);
  flagged[1] = 4;
  expect_error(flagged, "voice_invalid", "voice.flags: reserved bits set");
  EXPECT_TRUE(eventually(
      [&] { return metric(port(), "embody_voice_frames_dropped_total{reason=\"invalid\"}") >= invalid_before + 3; }, 2s));
  // None of the three decoded: their whole frames count, 513 + 8 + 68 bytes.
  EXPECT_GE(metric(port(), "embody_voice_bytes_dropped_total"), bytes_before + 513 + 8 + 68);

  // Still talking: a good frame after the bad ones is relayed.
  Heard first;
  std::thread r1([&] { first = listen(b, 600ms); });
  a.send_binary(voice_frame(ida, 3));
  r1.join();
  EXPECT_EQ(first.seqs_of(ida), std::set<uint16_t>{3});

  // A flood: 100 frames at once. The bucket lets its burst through (15 at 60/s), the rest are
  // dropped with one voice_rate (under the 100 drops a second that would close it as a flooder).
  Heard flood;
  std::thread r2([&] { flood = listen(b, 800ms); });
  for (uint16_t s = 1000; s < 1100; ++s) a.send_binary(voice_frame(ida, s));
  auto e = a.read_type("error");
  ASSERT_TRUE(e);
  EXPECT_EQ(json::parse(*e)["code"], "voice_rate");
  r2.join();
  EXPECT_GE(flood.seqs_of(ida).size(), 8u);   // some of the flood was relayed (the queue holds 8
  EXPECT_LE(flood.seqs_of(ida).size(), 30u);  // per tick); never more than the burst and the rate
  EXPECT_FALSE(a.closed());

  // Without the feature, a voice frame is a kind this session may not send: fatal, 1003.
  WsClient plain;
  join_with(plain, port(), "p", "limits", json());
  plain.send_binary(voice_frame(9, 1));
  auto fatal = plain.read_type("error");
  ASSERT_TRUE(fatal);
  EXPECT_EQ(json::parse(*fatal)["code"], "bad_frame_kind");
  EXPECT_EQ(json::parse(*fatal)["message"], "voice.kind: 3 needs the \"voice\" feature");
  EXPECT_TRUE(eventually([&] { return plain.read(100ms), plain.closed(); }, 2s));
  EXPECT_EQ(plain.close_code(), 1003);
}

// A listener that stops reading loses the voice with the snapshots that replace each other in its
// slot (latest wins, counted as replaced); the others hear every frame.
TEST_F(VoiceTest, ASlowListenerLosesOldVoiceAndNoOneElseDoes) {
  WsClient a, b;
  const uint32_t ida = join_with(a, port(), "a", "slow", json::array({"voice"}))["id"];
  join_with(b, port(), "b", "slow", json::array({"voice"}));
  RawStalledClient stalled(port(), "slow", hello_with("stalled", "slow", json::array({"voice"})));
  const double replaced_before = metric(port(), "embody_voice_frames_dropped_total{reason=\"replaced\"}");
  Heard hb;
  std::thread r([&] { hb = listen(b, 2200ms); });
  // A second of speech in the largest packets: the stalled socket's 4 KB window fills at once.
  for (uint16_t seq = 1; seq <= 50; ++seq) {
    const auto data = packet(ida, seq, p::kMaxVoicePayload);
    a.send_binary(p::encode_voice(p::VoiceFrame{0, seq, seq, data}));
    std::this_thread::sleep_for(20ms);
  }
  r.join();
  EXPECT_EQ(hb.seqs_of(ida).size(), 50u);
  EXPECT_EQ(hb.bad_snapshots, 0u);
  EXPECT_TRUE(eventually(
      [&] { return metric(port(), "embody_voice_frames_dropped_total{reason=\"replaced\"}") > replaced_before + 10; }, 2s));
}

// Voice before hello is hello_required, like any binary frame.
TEST_F(VoiceTest, VoiceBeforeHelloIsRefused) {
  WsClient c;
  c.connect(port());
  c.send_binary(voice_frame(1, 1));
  auto e = c.read_type("error");
  ASSERT_TRUE(e);
  EXPECT_EQ(json::parse(*e)["code"], "hello_required");
}

std::string token(const std::string& extra) {
  return server::sign_token(R"({"sub":"ada","rooms":["*"],"exp":)" + std::to_string(std::time(nullptr) + 600) + extra + "}",
                            "v0ice");
}

// With --auth-secret, "speak": false keeps a user's voice from the room (it still hears others).
TEST(VoiceTokens, ATokenCanDenySpeaking) {
  ServerProcess server({"--auth-secret", "v0ice"});
  WsClient muted, speaker, listener;
  const uint32_t idm = join_with(muted, server.port(), "m", "stage", json::array({"voice"}), token(R"(,"speak":false)"))["id"];
  const uint32_t ids = join_with(speaker, server.port(), "s", "stage", json::array({"voice"}), token(""))["id"];
  join_with(listener, server.port(), "l", "stage", json::array({"voice"}), token(R"(,"speak":true)"));
  Heard heard, muted_heard;
  std::thread r([&] { heard = listen(listener, 1200ms); });
  std::thread rm([&] { muted_heard = listen(muted, 1200ms); });
  std::thread s([&] { talk(speaker, ids, 1, 10); });
  talk(muted, idm, 1, 10);
  s.join();
  r.join();
  rm.join();
  EXPECT_TRUE(heard.seqs_of(idm).empty()) << "a user whose token says speak: false was heard";
  EXPECT_EQ(heard.seqs_of(ids).size(), 10u);
  EXPECT_EQ(muted_heard.seqs_of(ids).size(), 10u);  // it still hears
  // Told once (not once a frame: that would spend its error budget and close it).
  EXPECT_EQ(std::count(muted_heard.errors.begin(), muted_heard.errors.end(), "voice_forbidden"), 1);
  EXPECT_FALSE(muted.closed());
  EXPECT_GE(metric(server.port(), "embody_voice_frames_dropped_total{reason=\"forbidden\"}"), 10);
}

}  // namespace
}  // namespace embody::test
