// Fault tests (issue 9), each against a real embody-server process over loopback:
//   - a client that stops reading (memory bounded, the room's rate kept, the stalled one closed);
//   - 200 clients dropping at once without a close frame (FIN) or going silent (half-open as the
//     server sees it: nothing comes back, not even a pong);
//   - a client sending 10,000 malformed frames a second (closed by the error budget, its room
//     does not notice);
//   - pose values NaN, infinite, unnormalised, kilometres away (refused before the solver);
//   - SIGTERM under load (every client gets close 1001, exit status 0).
// Rates are compared with generous bounds (the machine running the tests is shared and loaded):
// a healthy client must keep at least half of its own undisturbed snapshot rate, where the
// failures these tests look for (a room's tick blocked by one client) drop it to near zero.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <atomic>
#include <mutex>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "client_helpers.hpp"
#include <embody/protocol/message_json.hpp>
#include <embody/protocol/pose_frame.hpp>
#include "server_process.hpp"
#include <embody/protocol/snapshot_frame.hpp>
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// Snapshots per second `c` receives over about `window` (other messages are read and skipped).
// A WsClient::read that times out leaves its Beast stream failed (every later read returns at
// once), so a live stream is never read with a short timeout: the window is checked between
// messages, which arrive every tick (14 ms at 72 Hz).
double snapshot_rate(WsClient& c, std::chrono::milliseconds window) {
  int n = 0;
  const auto start = Clock::now();
  while (Clock::now() - start < window) {
    auto m = c.read(3s);
    if (!m) break;
    if (m->binary) ++n;
  }
  return n / std::chrono::duration<double>(Clock::now() - start).count();
}

// ---------------------------------------------------------------------------------------------
// A client that stops reading. Its writes back up; snapshots are latest-wins per client, so the
// server holds at most one pending snapshot for it and its memory stays flat; the room's tick
// never waits for it, so a healthy client in the same room keeps its rate; after the stall
// timeout (1 s here) with a write not drained, the server closes it.
TEST(FaultTest, StalledReaderIsClosedWhileTheRoomKeepsItsRate) {
  ServerProcess server({"--stall-timeout-ms", "1000"});
  const uint16_t port = server.port();
  WsClient healthy;
  join(healthy, port, "healthy", "stall");
  const double base_rate = snapshot_rate(healthy, 1500ms);
  const double rss_before = metric(port, "process_resident_memory_bytes");
  ASSERT_GT(base_rate, 20) << "no steady snapshot stream to compare with";

  // Two stalled readers: one that only stops reading, one that also keeps asking for pongs
  // (a stream of replies the server must queue for a client that does not take them).
  RawStalledClient quiet(port, "stall");
  RawStalledClient chatty(port, "stall");
  std::atomic<bool> stop{false};
  std::atomic<long> pings{0};
  std::thread pinger([&] {
    const std::string ping = R"({"type":"ping","t":1})";
    while (!stop) {
      try {
        for (int i = 0; i < 50; ++i) chatty.send_text(ping);
        pings += 50;
      } catch (const std::exception&) {
        return;  // closed by the server: the point of the test
      }
      std::this_thread::sleep_for(5ms);  // ~10,000 pings a second
    }
  });

  // The healthy client's rate while the others stall, over 4 s (the stall timeout is 1 s).
  const auto start = Clock::now();
  const double rate = snapshot_rate(healthy, 4000ms);
  const double rss_during = metric(port, "process_resident_memory_bytes");
  // Both closed by now, or soon: kernel buffers take a moment to fill before a write blocks.
  double stalled_closed = metric(port, "embody_stalled_closed_total");
  while (stalled_closed < 2 && Clock::now() - start < 15s) {
    std::this_thread::sleep_for(100ms);
    stalled_closed = metric(port, "embody_stalled_closed_total");
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  stop = true;
  pinger.join();

  std::printf("[ stall ] healthy client: %.1f snapshots/s before, %.1f during; rss %.1f -> %.1f MB; "
              "%ld pings sent by the chatty stalled client; stalled_closed %.0f at %.1f s\n",
              base_rate, rate, rss_before / 1e6, rss_during / 1e6, pings.load(), stalled_closed, seconds);
  EXPECT_GE(rate, 0.5 * base_rate) << "the room slowed down for a client that does not read";
  // Bounded: a client that does not read costs at most a snapshot buffer and the replies of one
  // stall timeout, far under 64 MB (a queue growing with what the client sends would not be).
  EXPECT_LT(rss_during - rss_before, 64e6);
  // Both are closed: the chatty one as soon as its unread replies pass the queue bound, the quiet
  // one when its snapshots have filled its 4 KB window and no write drained for the stall timeout.
  EXPECT_GE(stalled_closed, 2) << server.log().substr(0, 4000);
  EXPECT_TRUE(chatty.closed_by_server(5s));
  EXPECT_TRUE(quiet.closed_by_server(5s)) << "the quiet non-reader was never closed";
  EXPECT_NE(server.log().find("no write drained for 1000 ms"), std::string::npos);
  // And the room goes on for the healthy one.
  EXPECT_GT(snapshot_rate(healthy, 500ms), 10);
}

// ---------------------------------------------------------------------------------------------
// 200 clients drop at once, none with a close frame: 150 close their sockets (the server reads
// EOF), 50 simply go silent with their sockets open (no reads, no pongs: a half-open peer as the
// server sees it, found only by the keep-alive ping's 20 s idle timeout). The server must notice
// every one: connections back to the baseline, peer_left to a survivor in each room.
TEST(FaultTest, TwoHundredClientsDroppingAtOnceAreNoticed) {
  // A long hello timeout: connections that never said hello are found by the pings alone. A long
  // stall timeout: the silent ones must be found by the keep-alive pings, not by their backlog.
  // All 200 (and the survivors) come from 127.0.0.1: past max-connections-per-ip's default.
  ServerProcess server({"--hello-timeout-ms", "120000", "--stall-timeout-ms", "600000", "--max-connections-per-ip", "1000"});
  const uint16_t port = server.port();
  constexpr int kRooms = 4, kPerRoom = 50, kSilentPerRoom = 12;  // 48 silent + 152 closed = 200
  std::vector<std::unique_ptr<WsClient>> survivors;
  std::vector<std::set<uint32_t>> ids(kRooms), left(kRooms);
  std::mutex mutex;
  std::vector<std::unique_ptr<WsClient>> doomed;
  std::vector<bool> silent;
  for (int r = 0; r < kRooms; ++r) {
    survivors.push_back(std::make_unique<WsClient>());
    join(*survivors.back(), port, "survivor", "drop" + std::to_string(r));
  }
  // Each survivor is read all along by its own thread (it alone touches its client), noting
  // every peer_left; snapshots keep its stream busy, so its reads never time out.
  std::atomic<bool> stop{false};
  std::vector<std::thread> readers;
  for (int r = 0; r < kRooms; ++r)
    readers.emplace_back([&, r] {
      while (!stop) {
        auto m = survivors[r]->read(3s);
        if (!m) return;
        if (m->binary) continue;
        auto j = json::parse(m->data, nullptr, false);
        if (j.is_object() && j.value("type", "") == "peer_left") {
          std::lock_guard lock(mutex);
          left[r].insert(j["id"].get<uint32_t>());
        }
      }
    });
  for (int r = 0; r < kRooms; ++r)
    for (int i = 0; i < kPerRoom; ++i) {
      doomed.push_back(std::make_unique<WsClient>());
      const uint32_t id = join(*doomed.back(), port, "d" + std::to_string(i), "drop" + std::to_string(r));
      std::lock_guard lock(mutex);
      ids[r].insert(id);
      silent.push_back(i < kSilentPerRoom);
    }
  // 8 more connections that upgrade and then say nothing at all: no room, so nothing is written
  // to them but Beast's pings; only the idle timeout can find them.
  constexpr int kMute = 8;
  for (int i = 0; i < kMute; ++i) {
    doomed.push_back(std::make_unique<WsClient>());
    doomed.back()->connect(port);
    silent.push_back(true);
  }
  // The last upgrades are counted as the server accepts them: wait for all of them.
  const double everyone = kRooms * (kPerRoom + 1) + kMute;
  for (auto until = Clock::now() + 10s; metric(port, "embody_connections") != everyone && Clock::now() < until;)
    std::this_thread::sleep_for(50ms);
  const double before = metric(port, "embody_connections");
  size_t left_early = 0;
  {
    std::lock_guard lock(mutex);
    for (int r = 0; r < kRooms; ++r) left_early += left[r].size();
  }
  EXPECT_EQ(before, everyone);
  EXPECT_EQ(left_early, 0u) << "someone left before the drop";

  const auto dropped_at = Clock::now();
  for (size_t i = 0; i < doomed.size(); ++i)
    if (!silent[i]) doomed[i]->drop_without_close();  // FIN, no close frame
  // (the silent ones are never read or written again)
  const size_t in_rooms = kRooms * kPerRoom;
  const size_t expected_closed = doomed.size() - std::count(silent.begin(), silent.end(), true);
  // The half-open ones need the idle timeout (20 s): allow 30 s in all.
  double closed_seen_s = -1;
  bool all = false;
  while (!all && Clock::now() - dropped_at < 30s) {
    std::this_thread::sleep_for(100ms);
    size_t got = 0;
    {
      std::lock_guard lock(mutex);
      for (int r = 0; r < kRooms; ++r) got += left[r].size();
    }
    if (closed_seen_s < 0 && got >= expected_closed)
      closed_seen_s = std::chrono::duration<double>(Clock::now() - dropped_at).count();
    all = got == in_rooms && metric(port, "embody_connections") == kRooms;
  }
  const double all_seen_s = std::chrono::duration<double>(Clock::now() - dropped_at).count();
  const double connections = metric(port, "embody_connections");
  const double stalled = metric(port, "embody_stalled_closed_total");
  stop = true;
  for (auto& t : readers) t.join();
  std::printf("[ drop ] %zu closed sockets noticed within %.1f s; all %zu (%zu silent in rooms, %d mute "
              "before hello) within %.1f s; connections %.0f; closed as stalled %.0f\n",
              expected_closed, closed_seen_s, doomed.size(), doomed.size() - expected_closed - kMute, kMute,
              all_seen_s, connections, stalled);
  for (int r = 0; r < kRooms; ++r) EXPECT_EQ(left[r], ids[r]) << "room " << r;
  EXPECT_EQ(connections, kRooms);
  EXPECT_EQ(stalled, 0) << "the silent ones were to be found by the pings";
  // FIN-closed peers are seen at once; allow the same generous margin as the idle timeout.
  EXPECT_GE(closed_seen_s, 0);
  EXPECT_LT(closed_seen_s, 20.0);
  EXPECT_LT(all_seen_s, 30.0);
}

// ---------------------------------------------------------------------------------------------
// One client sends 10,000 malformed frames a second: the error budget (20 a second) closes it
// with 1008 after a fatal error; the rest of its room keeps its snapshot rate.
TEST(FaultTest, MalformedFloodIsClosedAndTheRoomDoesNotNotice) {
  ServerProcess server;
  const uint16_t port = server.port();
  WsClient victim, flooder;
  const uint32_t victim_id = join(victim, port, "victim", "flood");
  join(flooder, port, "flooder", "flood");
  const double base_rate = snapshot_rate(victim, 1500ms);
  ASSERT_GT(base_rate, 20);

  std::atomic<bool> write_failed{false};
  std::atomic<long> sent{0};
  std::thread flood([&] {
    const auto start = Clock::now();
    // Up to 3 s at 10,000 frames a second: 100 every 10 ms. Broken JSON is a non-fatal error
    // (bad_json), so only the error budget can close this client (a frame of an unknown kind
    // would be fatal at once: close 1003).
    while (Clock::now() - start < 3s) {
      try {
        for (int i = 0; i < 100; ++i) {
          flooder.send_text(i % 2 ? "{\"type\":\"hello\",\"protocol\":" : "not json at all");
          ++sent;
        }
      } catch (const std::exception&) {
        write_failed = true;  // the server has closed the connection
        return;
      }
      std::this_thread::sleep_for(10ms);
    }
  });
  const double rate = snapshot_rate(victim, 3000ms);
  flood.join();

  // The flooder's side: errors, one of them fatal, then close 1008.
  bool fatal = false;
  int errors = 0;
  while (auto m = flooder.read(2s)) {
    if (m->binary) continue;
    auto j = json::parse(m->data);
    if (j.value("type", "") == "error") {
      ++errors;
      fatal = fatal || j.value("fatal", false);
    }
  }
  std::printf("[ flood ] %ld malformed frames sent (write failed: %d); %d errors back, fatal %d, close %u; "
              "victim %.1f snapshots/s before, %.1f during\n",
              sent.load(), int(write_failed.load()), errors, int(fatal), flooder.close_code(), base_rate, rate);
  EXPECT_TRUE(fatal);
  EXPECT_TRUE(flooder.closed());
  EXPECT_EQ(flooder.close_code(), 1008);
  EXPECT_LE(errors, 40) << "the budget is 20 errors a second";
  EXPECT_GE(rate, 0.5 * base_rate);
  // The victim is still in the room and served.
  WsClient probe;
  join(probe, port, "probe", "flood");
  auto s = probe.read_until([](const WsMessage& m) { return m.binary; }, 2s);
  ASSERT_TRUE(s);
  auto snap = protocol::decode_snapshot(s->bytes());
  ASSERT_TRUE(snap);
  bool victim_there = false;
  for (const auto& e : snap->entries) victim_there = victim_there || e.id == victim_id;
  EXPECT_TRUE(victim_there);
}

// ---------------------------------------------------------------------------------------------
// Poses with NaN, infinity, an unnormalised rotation, a position kilometres away: refused with
// pose_invalid before the solver. Seen from another client: the sender's entry stays finite and
// its ack_seq never reaches a bad frame's seq; a good frame afterwards is solved again.
TEST(FaultTest, BadPoseValuesNeverReachTheSolver) {
  ServerProcess server;
  const uint16_t port = server.port();
  WsClient sender, observer;
  const uint32_t id = join(sender, port, "sender", "poses");
  join(observer, port, "observer", "poses");

  auto entry_of = [&](const protocol::Snapshot& s) -> const protocol::SnapshotEntry* {
    for (const auto& e : s.entries)
      if (e.id == id) return &e;
    return nullptr;
  };
  auto all_finite = [](const protocol::SnapshotEntry& e) {
    bool ok = std::isfinite(e.scale) && std::isfinite(e.root_position.x) && std::isfinite(e.root_position.y) &&
              std::isfinite(e.root_position.z) && std::isfinite(e.hips_translation.x) &&
              std::isfinite(e.hips_translation.y) && std::isfinite(e.hips_translation.z) &&
              std::isfinite(e.root_rotation.w);
    for (int b = 0; b < e.bone_count; ++b)
      ok = ok && std::isfinite(e.bones[b].x) && std::isfinite(e.bones[b].y) && std::isfinite(e.bones[b].z) &&
           std::isfinite(e.bones[b].w);
    // A solved avatar stands in the room, not kilometres away.
    return ok && std::fabs(e.root_position.x) < 100 && std::fabs(e.root_position.y) < 100 &&
           std::fabs(e.root_position.z) < 100;
  };
  // Reads the observer's snapshots until the sender's ack_seq is `seq` (or `window` passes);
  // checks every entry seen on the way.
  auto watch = [&](uint16_t seq, std::chrono::milliseconds window, bool& finite) {
    uint16_t last = 0;
    const auto end = Clock::now() + window;
    while (Clock::now() < end) {
      auto m = observer.read(500ms);
      if (!m || !m->binary) continue;
      auto s = protocol::decode_snapshot(m->bytes());
      if (!s) continue;
      if (auto* e = entry_of(*s)) {
        finite = finite && all_finite(*e);
        last = e->ack_seq;
        if (last == seq) break;
      }
    }
    return last;
  };

  // Good frames 1..10, solved.
  for (uint16_t seq = 1; seq <= 10; ++seq) {
    sender.send_binary(protocol::encode_pose(standing_pose(seq)));
    std::this_thread::sleep_for(10ms);
  }
  bool finite = true;
  ASSERT_EQ(watch(10, 3000ms, finite), 10);
  ASSERT_TRUE(finite);

  const float nan = std::nanf(""), inf = std::numeric_limits<float>::infinity();
  struct Bad {
    const char* what;
    std::function<void(protocol::PoseFrame&)> spoil;
  };
  const std::vector<Bad> bad = {
      {"head.position.y NaN", [&](protocol::PoseFrame& p) { p.head.position.y = nan; }},
      {"right.position.x +inf", [&](protocol::PoseFrame& p) { p.right.position.x = inf; }},
      {"left.rotation.w -inf", [&](protocol::PoseFrame& p) { p.left.rotation.w = -inf; }},
      {"head.rotation NaN", [&](protocol::PoseFrame& p) { p.head.rotation = {nan, nan, nan, nan}; }},
      {"head.rotation length 2", [&](protocol::PoseFrame& p) { p.head.rotation = {0, 0, 0, 2}; }},
      {"right.rotation length 0", [&](protocol::PoseFrame& p) { p.right.rotation = {0, 0, 0, 0}; }},
      {"head 5 km away", [&](protocol::PoseFrame& p) { p.head.position = {5000.0f, 1.6f, 0.0f}; }},
      {"left hand 3 km up", [&](protocol::PoseFrame& p) { p.left.position = {0.0f, 3000.0f, 0.0f}; }},
      {"everything huge", [&](protocol::PoseFrame& p) {
         p.head.position = {3e38f, -3e38f, 3e38f};
         p.left.position = p.right.position = p.head.position;
       }},
  };
  uint16_t seq = 100;
  for (const auto& b : bad) {
    SCOPED_TRACE(b.what);
    auto p = standing_pose(++seq);
    b.spoil(p);
    sender.send_binary(protocol::encode_pose(p));
    auto e = sender.read_type("error", 3s);
    ASSERT_TRUE(e);
    auto j = json::parse(*e);
    EXPECT_EQ(j["code"], "pose_invalid") << j.dump();
    EXPECT_FALSE(j.value("fatal", false));
    std::this_thread::sleep_for(60ms);  // stay well inside the error budget of 20 a second
  }
  // None of them was solved: over half a second of snapshots, ack_seq stays 10 and all is finite.
  finite = true;
  EXPECT_EQ(watch(0xffff, 600ms, finite), 10);
  EXPECT_TRUE(finite);

  // Within reach of the decoder's limits but not of a body: the right hand 10 m from the head.
  // Refused part by part (pose_invalid), the hand held where it was; what the solver gets is
  // still a plausible pose, so the entry stays finite.
  {
    auto p = standing_pose(150);
    p.right.position = {10.0f, 1.0f, 0.0f};
    sender.send_binary(protocol::encode_pose(p));
    auto e = sender.read_type("error", 3s);
    ASSERT_TRUE(e);
    EXPECT_EQ(json::parse(*e)["code"], "pose_invalid");
    finite = true;
    watch(150, 1000ms, finite);
    EXPECT_TRUE(finite);
  }

  // Still a working client: a good frame after the bad ones is solved; its head rotation is a
  // little off unit length (|q| = 1.005, inside the tolerance) and is normalised, not refused.
  auto good = standing_pose(200);
  good.head.rotation = {0.0f, 0.0f, 0.0f, 1.005f};
  sender.send_binary(protocol::encode_pose(good));
  finite = true;
  EXPECT_EQ(watch(200, 3000ms, finite), 200);
  EXPECT_TRUE(finite);
  EXPECT_FALSE(sender.closed());
}

// ---------------------------------------------------------------------------------------------
// SIGTERM while 50 clients send poses: each gets server_shutdown and close 1001; exit status 0.
TEST(FaultTest, SigtermUnderLoadClosesEveryoneWith1001) {
  ServerProcess server;
  const uint16_t port = server.port();
  constexpr int kClients = 50;
  std::vector<std::unique_ptr<WsClient>> clients;
  for (int i = 0; i < kClients; ++i) {
    clients.push_back(std::make_unique<WsClient>());
    join(*clients.back(), port, "load" + std::to_string(i), i % 2 ? "load-a" : "load-b");
  }
  struct Outcome {
    long poses = 0, snapshots = 0;
    bool shutdown_error = false;
    uint16_t close_code = 0;
  };
  std::vector<Outcome> out(kClients);
  std::vector<std::thread> threads;
  // One thread per client: it alone sends on and reads its client (poses at ~40 Hz).
  for (int i = 0; i < kClients; ++i)
    threads.emplace_back([&, i] {
      WsClient& c = *clients[i];
      Outcome& o = out[i];
      uint16_t seq = 0;
      auto last_send = Clock::now() - 1s;
      const auto give_up = Clock::now() + 20s;
      bool send_failed = false;
      while (!c.closed() && Clock::now() < give_up) {
        if (!send_failed && !o.shutdown_error && Clock::now() - last_send > 25ms) {
          try {
            c.send_binary(protocol::encode_pose(standing_pose(++seq)));
            ++o.poses;
          } catch (const std::exception&) {
            send_failed = true;  // closing: keep reading for the close frame
          }
          last_send = Clock::now();
        }
        auto m = c.read(3s);  // never a short timeout (see snapshot_rate); snapshots come every tick
        if (!m) continue;
        if (m->binary) {
          ++o.snapshots;
          continue;
        }
        auto j = json::parse(m->data, nullptr, false);
        if (j.is_object() && j.value("type", "") == "error" && j.value("code", "") == "server_shutdown")
          o.shutdown_error = true;
      }
      o.close_code = c.close_code();
    });
  std::this_thread::sleep_for(2s);  // under load
  const int status = server.terminate(10s);
  for (auto& t : threads) t.join();
  long poses = 0, snapshots = 0;
  int with_1001 = 0, with_error = 0;
  for (const auto& o : out) {
    poses += o.poses;
    snapshots += o.snapshots;
    with_1001 += o.close_code == 1001;
    with_error += o.shutdown_error;
  }
  std::printf("[ sigterm ] %d clients, %ld poses sent, %ld snapshots received; exit status %d; "
              "server_shutdown error %d/%d, close 1001 %d/%d\n",
              kClients, poses, snapshots, status, with_error, kClients, with_1001, kClients);
  EXPECT_EQ(status, 0) << server.log().substr(0, 4000);
  EXPECT_GT(poses, kClients * 20) << "not under load";
  EXPECT_EQ(with_error, kClients);
  EXPECT_EQ(with_1001, kClients);
}

}  // namespace
}  // namespace embody::test
