// Regression tests for issue 13 ("no client can break the server"), one per trigger, each against
// a real embody-server over loopback and each asserting the behaviour of the redesign
// (README.md, Security and Architecture): written to fail on the server before it, pass after.
//   1. a member that stops reading while the room broadcasts (segfault in Room::broadcast_text);
//   2. a join while unread snapshots are held (use after free of the old room's snapshot pool:
//      seen by valgrind or ASan, EMBODY_SERVER_WRAPPER="valgrind -q" on a release build);
//   3. hello then an immediate TCP close (ghost members that never leave);
//   6. idle TCP connections: an HTTP connection cap, and an accept loop that backs off at EMFILE;
//   7. the smaller ones: catalog-only avatar files, token expiry during the session, a corrected
//      hello after a refusal, rate limits on set_avatar, no client text echoed in errors, join
//      hopping.
// The cluster triggers (3 with --redis, 4, 5) are in cluster_reliability_test.cpp.
// Waits poll for their condition with generous deadlines (the machine is shared and loaded); the
// only fixed window measured is the CPU time of the accept loop.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "client_helpers.hpp"
#include "session/jwt.hpp"
#include <embody/protocol/pose_frame.hpp>
#include "server_process.hpp"
#include <embody/protocol/snapshot_frame.hpp>
#include "test_messages.hpp"
#include "test_paths.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

// Whether /healthz answers 200 within `within` (a connection refused or timed out is retried).
bool healthz_ok(uint16_t port, std::chrono::milliseconds within) {
  return eventually(
      [&] {
        try {
          return http_get(port, "/healthz").status == 200;
        } catch (const std::exception&) {
          return false;
        }
      },
      within);
}

std::vector<std::string> catalog_ids(uint16_t port) {
  std::vector<std::string> ids;
  for (const auto& a : json::parse(http_get(port, "/api/avatars").body)) ids.push_back(a["id"]);
  return ids;
}

std::string set_avatar(const std::string& id) { return json{{"type", "set_avatar"}, {"avatar", id}}.dump(); }
std::string join_msg(const std::string& room) { return json{{"type", "join"}, {"room", room}}.dump(); }

// Reads `c` until the server closes it or `within` passes; whether it closed.
bool closed_within(WsClient& c, std::chrono::milliseconds within) {
  c.read_until([](const WsMessage&) { return false; }, within);
  return c.closed();
}

// The ids in the next snapshot `c` receives (within 3 s), or nullopt.
std::optional<std::set<uint32_t>> next_snapshot_ids(WsClient& c) {
  auto m = c.read_until([](const WsMessage& m) { return m.binary; }, 3s);
  if (!m) return std::nullopt;
  auto s = protocol::decode_snapshot(m->bytes());
  if (!s) return std::nullopt;
  std::set<uint32_t> ids;
  for (const auto& e : s->entries) ids.insert(e.id);
  return ids;
}

// A fresh client in `room` is served: welcome, then a snapshot. The server is not just alive but
// still running rooms.
void expect_new_client_served(uint16_t port, const std::string& room) {
  WsClient d;
  ASSERT_NO_THROW(d.connect(port));
  d.send_text(hello("newcomer", room));
  auto w = next_of(d, {"welcome", "error"});
  ASSERT_EQ(w.value("type", ""), "welcome") << w.dump();
  EXPECT_TRUE(d.read_until([](const WsMessage& m) { return m.binary; }, 3s)) << "no snapshot after the welcome";
}

// A TCP connection that sends nothing (an idle HTTP client as the server sees it).
int idle_tcp_connection(uint16_t port) {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

size_t open_fds(pid_t pid) {
  std::error_code ec;
  size_t n = 0;
  const fs::path dir = "/proc/" + std::to_string(pid) + "/fd";
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) ++n;
  return n;
}

// utime + stime of `pid`, seconds (/proc/PID/stat fields 14 and 15, after the command in parens).
double cpu_seconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), {});
  std::istringstream rest(stat.substr(stat.rfind(')') + 2));
  std::string field;
  long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stol(field);
    if (i == 15) stime = std::stol(field);
  }
  return double(utime + stime) / double(sysconf(_SC_CLK_TCK));
}


std::string token_for(const std::string& rooms_json, int64_t exp_offset_s, const std::string& secret = "s3cret") {
  return server::sign_token(R"({"sub":"ada","rooms":)" + rooms_json + R"(,"exp":)" +
                                std::to_string(std::time(nullptr) + exp_offset_s) + "}",
                            secret);
}

std::string hello_with_token(const std::string& token, const std::string& room,
                             const std::string& avatar = "embody_mixamo_t") {
  return json{{"type", "hello"}, {"protocol", 1}, {"name", "x"}, {"room", room}, {"avatar", avatar}, {"token", token}}
      .dump();
}

// ---------------------------------------------------------------------------------------------
// Trigger 1. A member that never reads, while another floods valid set_avatar and a third joins
// and leaves: every broadcast (peer_avatar, peer_joined, peer_left) goes to the stalled member
// too. Before: its queue passed 1,024 messages inside the broadcast loop, close_stalled ran
// inline and erased it from the very vector being iterated (segfault). After: a broadcast
// iterates a snapshot of its members and the flood is rate limited; the server lives.
TEST(ReliabilityTest, SlowMemberDuringBroadcastsDoesNotCrash) {
  // A long stall timeout: the stalled member is to be closed by its queue filling during a
  // broadcast (the crashing path), not by the periodic stall check beforehand.
  ServerProcess server({"--stall-timeout-ms", "60000"});
  const uint16_t port = server.port();
  const auto ids = catalog_ids(port);
  ASSERT_GE(ids.size(), 2u);
  RawStalledClient slow(port, "r");  // says hello, never reads (a 4 KB receive window)
  ASSERT_EQ(gauge_settles(port, "embody_users", 1, 5s), 1);
  WsClient b;
  join(b, port, "flooder", "r");
  // Let the stalled member's socket buffers fill with snapshots, so that what follows queues.
  std::this_thread::sleep_for(1500ms);

  std::atomic<int> churned{0};
  std::thread churn([&] {
    for (int i = 0; i < 50; ++i) {
      try {
        WsClient c;
        join(c, port, "churn" + std::to_string(i), "r");
        c.close();
        ++churned;
      } catch (const std::exception&) {
        // refused or the server is gone: the assertions below say which
      }
    }
  });
  int sent = 0;
  try {
    for (; sent < 1500; ++sent) b.send_text(set_avatar(ids[sent % 2]));
  } catch (const std::exception&) {
    // The server may close a flooder (1008): tolerated, as long as it lives.
  }
  churn.join();
  std::printf("[ slow member ] %d set_avatar sent, %d joins and leaves\n", sent, churned.load());

  // Half a second for a crash still on its way to show (a death is what this test looks for).
  const bool died = eventually([&] { return !server.running(); }, 500ms);
  ASSERT_FALSE(died) << "the server died, exit status " << server.exit_status() << "; log tail: "
                     << server.log().substr(server.log().size() > 2000 ? server.log().size() - 2000 : 0);
  EXPECT_TRUE(healthz_ok(port, 5s));
  expect_new_client_served(port, "r");
}

// ---------------------------------------------------------------------------------------------
// Trigger 2. A session holds snapshot buffers of its room's pool while its writes are stalled
// (one in flight, one pending); a join replaces the session's only reference to the old room,
// whose pool dies with it once its last member has left; the session later releases (and writes)
// freed buffers. A release build mostly shows nothing (here 1 run in 10 aborted when the writes
// failed); under EMBODY_SERVER_WRAPPER=valgrind (or in an ASan build) ServerProcess fails the test
// on the report, every run. After the redesign a snapshot buffer keeps its pool alive.
// Six stalled members, so that the room's snapshots (six entries) fill each one's socket within
// a fraction of a second and every one has a snapshot write in flight when it joins away: the
// in-flight buffer is released only when the write fails (at the end), long after the room died,
// so the fault is hit every run and not only when a tick races the room's end. One of them sends
// the issue's 600 pings (the redesign's ping bucket drops most and then closes it: allowed); the
// others 10, within the bucket, so that their joins reach the redesigned server too.
TEST(ReliabilityTest, JoinAfterUnreadPingsDoesNotUseFreedSnapshots) {
  ServerProcess server;
  const uint16_t port = server.port();
  constexpr int kStalled = 6;
  std::vector<std::unique_ptr<RawStalledClient>> stalled;
  for (int i = 0; i < kStalled; ++i)
    stalled.push_back(std::make_unique<RawStalledClient>(port, "uaf"));  // hello, then never reads
  ASSERT_EQ(gauge_settles(port, "embody_users", kStalled, 10s), kStalled);
  const std::string ping = R"({"type":"ping","t":1})";
  for (int i = 0; i < kStalled; ++i) {
    try {
      for (int n = 0; n < (i == 0 ? 600 : 10); ++n) stalled[i]->send_text(ping);
    } catch (const std::exception&) {
      // closed for flooding: allowed
    }
  }
  std::this_thread::sleep_for(1500ms);  // the trigger: pongs and snapshots back up first
  for (int i = 0; i < kStalled; ++i) {
    try {
      stalled[i]->send_text(join_msg("uaf-" + std::to_string(i)));
    } catch (const std::exception&) {
    }
  }
  std::this_thread::sleep_for(1s);  // the old room is gone; the new rooms tick

  ASSERT_TRUE(server.running()) << "exit status " << server.exit_status();
  EXPECT_TRUE(healthz_ok(port, 5s));
  expect_new_client_served(port, "uaf-1");
  // Their writes fail now: the buffers in flight are released.
  stalled.clear();
  EXPECT_EQ(gauge_settles(port, "embody_connections", 0, 10s), 0);
  EXPECT_TRUE(server.running()) << "exit status " << server.exit_status();
  // (The destructor stops the server and fails the test on a sanitizer or valgrind report.)
}

// ---------------------------------------------------------------------------------------------
// Trigger 3. hello, then the TCP socket closed at once (no close frame): the session finishes
// before its room adds it. Before: the room added it after its leave had run, and it stayed
// forever (the issue: 4 of 450 tries one at a time): frozen peers, rooms full of nobody, users
// counted that are not there. After: a member is added only if its session is still alive. Four
// threads of 100 tries: concurrent, the race is hit far more often (on the old server here the
// room kept 10 to 64 ghosts of 400 in every run; 64 is a full room).
TEST(ReliabilityTest, HelloThenImmediateCloseLeavesNoGhost) {
  // Every try may create the room again (it empties between them), all from 127.0.0.1: past
  // max-rooms-per-minute's default, which is not what this test is about.
  ServerProcess server({"--max-rooms-per-minute", "100000"});
  const uint16_t port = server.port();
  constexpr int kThreads = 4, kTries = 100;
  const int done = hello_then_drop(port, "ghost", kThreads, kTries);
  EXPECT_GE(done, kThreads * kTries * 9 / 10) << "most tries should connect";
  EXPECT_EQ(gauge_settles(port, "embody_connections", 0, 10s), 0);
  // Sessions are gone: nobody may be left in a room (the spec allows ~1 s to settle).
  const double users = gauge_settles(port, "embody_users", 0, 3s);
  const double rooms = gauge_settles(port, "embody_rooms", 0, 3s);
  std::printf("[ ghost ] %d hello+close; then users %.0f, rooms %.0f\n", done, users, rooms);
  EXPECT_EQ(users, 0) << "ghost members stayed";
  EXPECT_EQ(rooms, 0);
  WsClient fresh;
  fresh.connect(port);
  fresh.send_text(hello("fresh", "ghost"));
  auto w = next_of(fresh, {"welcome", "error"});
  ASSERT_EQ(w.value("type", ""), "welcome") << w.dump();
  EXPECT_EQ(w["peers"].size(), 0u) << "peers nobody is connected as: " << w["peers"].dump();
}

// ---------------------------------------------------------------------------------------------
// Trigger 6a. HTTP connections are capped (--max-http-connections): 200 TCP connections that
// send nothing must not each hold a descriptor in the server. Before: the cap counted WebSockets
// only and every idle connection stayed open (until the 30 s header timeout); the old server also
// refuses the new flag at start.
TEST(ReliabilityTest, IdleTcpConnectionsAreCapped) {
  ServerProcess server({"--max-http-connections", "16"});
  const uint16_t port = server.port();
  const pid_t pid = server.pid();
  ASSERT_TRUE(healthz_ok(port, 5s));
  const size_t base = open_fds(pid);
  std::vector<int> fds;
  for (int i = 0; i < 200; ++i)
    if (int fd = idle_tcp_connection(port); fd >= 0) fds.push_back(fd);
  ASSERT_EQ(fds.size(), 200u) << "the kernel's backlog takes them all";
  // The server accepts (and, past its cap, closes at once) as fast as it can: its count must be
  // and stay bounded. The most seen over 2 s.
  size_t most = 0;
  for (auto until = Clock::now() + 2s; Clock::now() < until; std::this_thread::sleep_for(100ms))
    most = std::max(most, open_fds(pid));
  std::printf("[ http cap ] server fds: %zu at rest, at most %zu with 200 idle connections\n", base, most);
  EXPECT_LE(most, base + 16 + 8) << "idle connections beyond the cap hold descriptors";
  for (int fd : fds) close(fd);
  EXPECT_TRUE(healthz_ok(port, 2s));
}

// ---------------------------------------------------------------------------------------------
// Trigger 6b. At EMFILE the accept loop backs off (10 ms doubling to 1 s). The server runs with
// 64 descriptors (prlimit) and 100 idle connections wait: before, on_accept re-armed at once and
// spun (about 1 CPU-second per second per thread, /healthz timing out); after, it sleeps.
TEST(ReliabilityTest, AcceptBacksOffAtEmfile) {
  ServerProcess server({}, {"prlimit", "--nofile=64:64", "--"});
  const uint16_t port = server.port();
  const pid_t pid = server.pid();
  ASSERT_TRUE(healthz_ok(port, 5s));
  std::vector<int> fds;
  for (int i = 0; i < 100; ++i)
    if (int fd = idle_tcp_connection(port); fd >= 0) fds.push_back(fd);
  ASSERT_EQ(fds.size(), 100u);
  std::this_thread::sleep_for(500ms);  // the server takes what it can and runs out of descriptors
  const size_t held = open_fds(pid);
  const double before = cpu_seconds(pid);
  std::this_thread::sleep_for(3s);  // the one measured window (CPU time, not a wait)
  const double used = cpu_seconds(pid) - before;
  std::printf("[ emfile ] %zu fds held; %.2f CPU-seconds in 3 s\n", held, used);
  EXPECT_LT(used, 0.5) << "the accept loop spins at EMFILE";
  for (int fd : fds) close(fd);
  EXPECT_TRUE(healthz_ok(port, 5s)) << "the server does not recover once descriptors are free";
  EXPECT_TRUE(server.running());
}

// ---------------------------------------------------------------------------------------------
// Found by CI (ASan): connections that are not WebSockets yet outlived the server's parts at
// exit. At SIGTERM, 8 idle TCP connections and one with 64 pipelined avatar downloads that nobody
// reads (the server is blocked in its write): the server exits 0 with no sanitizer report (the
// ServerProcess destructor checks its log). Before: ~io_context destroyed those connections
// after main's ConnectionLimiter, and each gave its slot back to freed memory
// (heap-use-after-free; seen by an ASan build, or by valgrind on a release build).
TEST(ReliabilityTest, SigtermWithHttpConnectionsOpenExitsCleanly) {
  ServerProcess server;
  const uint16_t port = server.port();
  const pid_t pid = server.pid();
  ASSERT_TRUE(healthz_ok(port, 5s));
  const size_t base = open_fds(pid);
  std::vector<int> fds;
  for (int i = 0; i < 8; ++i)
    if (int fd = idle_tcp_connection(port); fd >= 0) fds.push_back(fd);
  const int downloader = idle_tcp_connection(port);
  ASSERT_GE(downloader, 0);
  fds.push_back(downloader);
  std::string requests;
  for (int i = 0; i < 64; ++i) requests += "GET /avatars/embody_mixamo_t HTTP/1.1\r\nHost: localhost\r\n\r\n";
  ASSERT_EQ(send(downloader, requests.data(), requests.size(), MSG_NOSIGNAL), ssize_t(requests.size()));
  ASSERT_TRUE(eventually([&] { return open_fds(pid) >= base + fds.size(); }, 10s)) << "not all accepted";
  std::this_thread::sleep_for(300ms);  // the downloads fill the socket buffers
  EXPECT_EQ(server.terminate(30s), 0) << server.log();
  for (int fd : fds) close(fd);
}

// ---------------------------------------------------------------------------------------------
// Trigger 7a. /avatars/<id>/<file> serves only files the avatar's model references. Before: any
// file under the avatars folder (the generator script, the catalog's metadata, whatever lies
// beside a .gltf).
TEST(ReliabilityTest, AvatarRouteServesOnlyReferencedFiles) {
  {
    ServerProcess server;
    const uint16_t port = server.port();
    const auto ids = catalog_ids(port);
    ASSERT_FALSE(ids.empty());
    const std::string glb = "embody_mixamo_t";  // a single-file (.glb) avatar of assets/avatars
    ASSERT_NE(std::find(ids.begin(), ids.end(), glb), ids.end());
    EXPECT_EQ(http_get(port, "/avatars/" + glb).status, 200);
    for (const char* other : {"generate_avatars.py", "avatars.json", "LICENSE.md", "embody_blender_a.glb"}) {
      ASSERT_TRUE(fs::exists(source_dir() / "assets" / "avatars" / other)) << other;
      EXPECT_EQ(http_get(port, "/avatars/" + glb + "/" + other).status, 404) << other;
    }
  }
  // A .gltf avatar with its buffers, and a file it does not reference beside it: copied from the
  // corpus into a temporary assets folder (the web folder is not needed for these routes).
  auto corpus = corpus_dir();
  if (!corpus) GTEST_SKIP() << "the .gltf half: " << corpus_missing_message();
  const fs::path assets = fs::temp_directory_path() / ("embody_reliability_assets_" + std::to_string(getpid()));
  fs::remove_all(assets);
  fs::create_directories(assets / "avatars");
  std::vector<fs::path> folders;
  for (const auto& e : fs::directory_iterator(*corpus / "avatars"))
    if (e.is_directory() && fs::exists(e.path() / "scene.gltf")) folders.push_back(e.path());
  std::sort(folders.begin(), folders.end());
  // A few of the smallest, so that one humanoid is surely among them and the start is quick.
  std::sort(folders.begin(), folders.end(), [](const fs::path& a, const fs::path& b) {
    return fs::file_size(a / "scene.bin") < fs::file_size(b / "scene.bin");
  });
  if (folders.size() > 3) folders.resize(3);
  for (const auto& f : folders) {
    fs::copy(f, assets / "avatars" / f.filename(), fs::copy_options::recursive);
    std::ofstream(assets / "avatars" / f.filename() / "notes.txt") << "not part of the model\n";
  }
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{assets};
  ServerProcess server({"--assets", assets.string()});
  const uint16_t port = server.port();
  json gltf_avatar;
  for (const auto& a : json::parse(http_get(port, "/api/avatars").body))
    if (a["url"].get<std::string>().ends_with(".gltf")) gltf_avatar = a;
  if (gltf_avatar.is_null()) GTEST_SKIP() << "none of the copied .gltf avatars was accepted";
  const std::string id = gltf_avatar["id"], url = gltf_avatar["url"];
  EXPECT_EQ(http_get(port, url).status, 200) << url;
  // The files the model references: its buffers' and images' relative URIs.
  std::ifstream in(assets / "avatars" / id / "scene.gltf");
  const json model = json::parse(in);
  std::vector<std::string> referenced;
  for (const char* list : {"buffers", "images"})
    if (model.contains(list))
      for (const auto& b : model[list])
        if (b.contains("uri") && b["uri"].get<std::string>().rfind("data:", 0) != 0) referenced.push_back(b["uri"]);
  ASSERT_FALSE(referenced.empty()) << "the model has no external buffer";
  for (const auto& r : referenced) EXPECT_EQ(http_get(port, "/avatars/" + id + "/" + r).status, 200) << r;
  EXPECT_EQ(http_get(port, "/avatars/" + id + "/notes.txt").status, 404) << "a file the model does not reference";
}

// ---------------------------------------------------------------------------------------------
// Trigger 7b. A token's exp is checked during the session: when it passes, the client gets
// token_expired (fatal) and close 4401. Before: exp was checked at hello only.
TEST(ReliabilityTest, TokenExpiryClosesTheSession) {
  ServerProcess server({"--auth-secret", "s3cret"});
  WsClient c;
  c.connect(server.port());
  c.send_text(hello_with_token(token_for(R"(["*"])", 2), "lab"));
  auto w = next_of(c, {"welcome", "error"});
  ASSERT_EQ(w.value("type", ""), "welcome") << w.dump();
  auto e = next_of(c, {"error"}, 5s);
  ASSERT_FALSE(e.is_null()) << "no error within 5 s of a token that expires 2 s after the hello";
  EXPECT_EQ(e["code"], "token_expired") << e.dump();
  EXPECT_TRUE(e.value("fatal", false));
  EXPECT_TRUE(closed_within(c, 3s));
  EXPECT_EQ(c.close_code(), 4401);
}

// ---------------------------------------------------------------------------------------------
// Trigger 7c. A hello refused by the room (room_full, too_many_rooms) leaves the session without
// identity: a corrected hello is welcomed. Before: already_joined. A second hello after a welcome
// is still already_joined. The refusal names no room (no client text echoed).
TEST(ReliabilityTest, CorrectedHelloAfterRoomFullIsWelcomed) {
  ServerProcess server({"--max-users-per-room", "1"});
  const uint16_t port = server.port();
  WsClient a, b;
  join(a, port, "a", "zzfullroomzz");
  b.connect(port);
  b.send_text(hello("b", "zzfullroomzz"));
  auto e = next_of(b, {"welcome", "error"});
  ASSERT_EQ(e.value("code", ""), "room_full") << e.dump();
  EXPECT_FALSE(e.value("fatal", false));
  EXPECT_EQ(e.dump().find("zzfullroomzz"), std::string::npos) << "the room name is echoed: " << e.dump();
  b.send_text(hello("b", "r2"));
  auto w = next_of(b, {"welcome", "error"});
  EXPECT_EQ(w.value("type", ""), "welcome") << w.dump();
  b.send_text(hello("b", "r3"));
  EXPECT_EQ(next_of(b, {"welcome", "error"}).value("code", ""), "already_joined");
}

TEST(ReliabilityTest, CorrectedHelloAfterTooManyRoomsIsWelcomed) {
  ServerProcess server({"--max-rooms", "1"});
  const uint16_t port = server.port();
  WsClient a, b;
  join(a, port, "a", "R0");
  b.connect(port);
  b.send_text(hello("b", "R1"));
  auto e = next_of(b, {"welcome", "error"});
  ASSERT_EQ(e.value("code", ""), "too_many_rooms") << e.dump();
  EXPECT_FALSE(e.value("fatal", false));
  b.send_text(hello("b", "R0"));  // the room that exists
  auto w = next_of(b, {"welcome", "error"});
  EXPECT_EQ(w.value("type", ""), "welcome") << w.dump();
  // A refused join leaves the session in no room; a later join may still succeed.
  WsClient c;
  join(c, port, "c", "R0");
  c.send_text(join_msg("R1"));
  EXPECT_EQ(next_of(c, {"welcome", "error"}).value("code", ""), "too_many_rooms");
  std::this_thread::sleep_for(1100ms);  // the join bucket (1/s, burst 3) is not the point here
  c.send_text(join_msg("R0"));
  auto w2 = next_of(c, {"welcome", "error"});
  EXPECT_EQ(w2.value("type", ""), "welcome") << w2.dump();
}

// ---------------------------------------------------------------------------------------------
// Trigger 7d. set_avatar (a broadcast to the whole room) is rate limited: 2 a second, burst 5.
// 200 in a burst reach the room as at most a dozen peer_avatar over 2 s, and the sender hears
// rate_limited. Before: all 200 were broadcast.
TEST(ReliabilityTest, SetAvatarFloodIsRateLimited) {
  ServerProcess server;
  const uint16_t port = server.port();
  const auto ids = catalog_ids(port);
  ASSERT_GE(ids.size(), 2u);
  WsClient observer, b;
  join(observer, port, "observer", "rl");
  const uint32_t b_id = join(b, port, "b", "rl");
  const json joined = next_of(observer, {"peer_joined"});
  ASSERT_EQ(joined.is_object() ? joined["peer"].value("id", 0u) : 0u, b_id) << joined.dump();
  int sent = 0;
  try {
    for (; sent < 200; ++sent) b.send_text(set_avatar(ids[sent % 2]));
  } catch (const std::exception&) {
    // closed for flooding (1008): allowed
  }
  // Snapshots arrive every tick, so this loop never waits on an idle stream.
  int peer_avatar = 0;
  for (auto until = Clock::now() + 2s; Clock::now() < until;) {
    auto m = observer.read(3s);
    if (!m) break;
    if (m->binary) continue;
    auto j = json::parse(m->data);
    if (j.value("type", "") == "peer_avatar" && j.value("id", 0u) == b_id) ++peer_avatar;
  }
  auto e = b.read_until(
      [](const WsMessage& m) {
        if (m.binary) return false;
        auto j = json::parse(m.data, nullptr, false);
        return j.is_object() && j.value("type", "") == "error" && j.value("code", "") == "rate_limited";
      },
      3s);
  std::printf("[ set_avatar flood ] %d sent; observer got %d peer_avatar in 2 s\n", sent, peer_avatar);
  EXPECT_LE(peer_avatar, 12);
  EXPECT_TRUE(e.has_value()) << "no rate_limited error for the flooder";
}

// ---------------------------------------------------------------------------------------------
// Trigger 7e. Error messages never echo client text: an avatar id, a room name, a token's alg.
// Before: "hello.avatar: no avatar 'X' in /api/avatars" and the like. The whole error message is
// checked, every field.
TEST(ReliabilityTest, ErrorsDoNotEchoClientText) {
  {
    ServerProcess server;
    const uint16_t port = server.port();
    WsClient c;
    c.connect(port);
    c.send_text(json{{"type", "hello"}, {"protocol", 1}, {"name", "n"}, {"room", "r"}, {"avatar", "zzsecretavatarzz"}}
                    .dump());
    auto e = next_of(c, {"welcome", "error"});
    ASSERT_EQ(e.value("code", ""), "unknown_avatar") << e.dump();
    EXPECT_EQ(e.dump().find("zzsecretavatarzz"), std::string::npos) << e.dump();
    WsClient d;
    join(d, port, "d", "r");
    d.send_text(set_avatar("zzsetavatarzz"));
    auto e2 = next_of(d, {"error"});
    ASSERT_EQ(e2.value("code", ""), "unknown_avatar") << e2.dump();
    EXPECT_EQ(e2.dump().find("zzsetavatarzz"), std::string::npos) << e2.dump();
  }
  ServerProcess server({"--auth-secret", "s3cret"});
  const uint16_t port = server.port();
  auto reply = [&](const std::string& hello_text) {
    WsClient c;
    c.connect(port);
    c.send_text(hello_text);
    return next_of(c, {"welcome", "error"});
  };
  const std::string bad_alg = server::base64url_encode(R"({"alg":"ZZALGZZ","typ":"JWT"})") + "." +
                              server::base64url_encode(R"({"sub":"ada","rooms":["*"],"exp":9999999999})") + "." + server::base64url_encode("sig");
  auto e3 = reply(hello_with_token(bad_alg, "a"));
  EXPECT_EQ(e3.value("type", ""), "error") << e3.dump();
  EXPECT_EQ(e3.dump().find("ZZALGZZ"), std::string::npos) << e3.dump();
  auto e4 = reply(hello_with_token(token_for(R"(["a"])", 600), "zzroomzz"));
  EXPECT_EQ(e4.value("code", ""), "room_forbidden") << e4.dump();
  EXPECT_EQ(e4.dump().find("zzroomzz"), std::string::npos) << e4.dump();
  // The same refusal for a join.
  WsClient c;
  c.connect(port);
  c.send_text(hello_with_token(token_for(R"(["a"])", 600), "a"));
  ASSERT_EQ(next_of(c, {"welcome", "error"}).value("type", ""), "welcome");
  c.send_text(join_msg("zzjoinroomzz"));
  auto e5 = next_of(c, {"error"});
  EXPECT_EQ(e5.value("code", ""), "room_forbidden") << e5.dump();
  EXPECT_EQ(e5.dump().find("zzjoinroomzz"), std::string::npos) << e5.dump();
}

// ---------------------------------------------------------------------------------------------
// Trigger 7f. A user sending poses hops through rooms as fast as its joins are answered: it is in
// one room's tick at a time, so at the end the last room lists exactly it and its watcher, and
// every room it left is gone. (Before, the same User was handed to the next room while the last
// one might still tick it; this was not seen to fail before the redesign.) Twelve rooms, not
// twenty: the redesign's join bucket (1/s, burst 3) paces the hops. The first three go as fast
// as their welcomes come, the rest a little over a second apart (within the bucket); should a
// join still be refused as rate_limited, it is sent again a second later.
TEST(ReliabilityTest, JoinHoppingLeavesOnlyTheLastRoom) {
  ServerProcess server;
  const uint16_t port = server.port();
  constexpr int kRooms = 12;
  const std::string last = "hop" + std::to_string(kRooms);
  WsClient watcher, hopper;
  const uint32_t watcher_id = join(watcher, port, "watcher", last);
  uint32_t hopper_id = join(hopper, port, "hopper", "hop1");
  uint16_t seq = 0;
  auto pose = [&] { hopper.send_binary(protocol::encode_pose(standing_pose(++seq))); };
  for (int r = 2; r <= kRooms; ++r) {
    if (r > 4)
      for (auto until = Clock::now() + 1050ms; Clock::now() < until; std::this_thread::sleep_for(25ms)) pose();
    pose();
    hopper.send_text(join_msg("hop" + std::to_string(r)));
    json w;
    for (int attempt = 0; attempt < 5; ++attempt) {
      pose();
      w = next_of(hopper, {"welcome", "error"});
      if (w.value("code", "") != "rate_limited") break;
      std::this_thread::sleep_for(1100ms);
      hopper.send_text(join_msg("hop" + std::to_string(r)));
    }
    ASSERT_EQ(w.value("type", ""), "welcome") << "room " << r << ": " << w.dump();
    hopper_id = w["id"];
  }
  for (int i = 0; i < 10; ++i) pose();
  const std::set<uint32_t> expected = {watcher_id, hopper_id};
  // Snapshots settle on the two of them, and stay so for half a second.
  bool settled = false;
  for (auto until = Clock::now() + 3s; !settled && Clock::now() < until;)
    if (auto ids = next_snapshot_ids(watcher)) settled = *ids == expected;
  ASSERT_TRUE(settled) << "the watcher's snapshots never listed exactly it and the hopper";
  for (auto until = Clock::now() + 500ms; Clock::now() < until;) {
    auto ids = next_snapshot_ids(watcher);
    ASSERT_TRUE(ids);
    EXPECT_EQ(*ids, expected);
  }
  EXPECT_EQ(gauge_settles(port, "embody_rooms", 1, 3s), 1) << "rooms the hopper left are still there";
  EXPECT_EQ(gauge_settles(port, "embody_users", 2, 3s), 2);
}

}  // namespace
}  // namespace embody::test
