// embody-sim: unit tests of its small parts, and the CI smoke test: a real embody-server on an
// ephemeral port, 50 simulated users in 2 rooms for 5 s; every user connected, received
// snapshots, and nothing errored. Not a timing test: no latency or CPU bound is asserted.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <fstream>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "metrics_scrape.hpp"
#include "report.hpp"
#include "server_process.hpp"
#include "sim_options.hpp"
#include "run_program.hpp"
#include "test_paths.hpp"

extern char** environ;

namespace embody::sim {
namespace {

TEST(SimOptions, AcceptsLoopbackUrlsOnly) {
  std::string error;
  auto u = parse_ws_url("ws://127.0.0.1:8080/ws", error);
  ASSERT_TRUE(u);
  EXPECT_EQ(u->host, "127.0.0.1");
  EXPECT_EQ(u->port, 8080);
  EXPECT_EQ(u->target, "/ws");
  EXPECT_TRUE(parse_ws_url("ws://localhost:1/ws", error));
  EXPECT_TRUE(parse_ws_url("ws://[::1]:9000/ws", error));
  EXPECT_FALSE(parse_ws_url("ws://10.0.0.1:8080/ws", error));
  EXPECT_NE(error.find("not loopback"), std::string::npos);
  EXPECT_FALSE(parse_ws_url("ws://example.com:80/ws", error));
  EXPECT_FALSE(parse_ws_url("wss://127.0.0.1:8080/ws", error));
  EXPECT_FALSE(parse_ws_url("ws://127.0.0.1/ws", error));
  EXPECT_FALSE(parse_ws_url("ws://127.0.0.1:99999/ws", error));
}

TEST(SimOptions, ParsesTheBriefsCommandLine) {
  auto p = parse_options({"--url", "ws://127.0.0.1:5/ws", "--users", "50", "--rooms", "2", "--rate", "72",
                          "--duration", "5", "--ramp", "1", "--motion", "a.bvh", "b.bvh", "--json", "out.json"});
  ASSERT_TRUE(p.options) << p.message;
  EXPECT_EQ(p.options->users, 50u);
  EXPECT_EQ(p.options->rooms, 2u);
  EXPECT_EQ(p.options->motions, (std::vector<std::string>{"a.bvh", "b.bvh"}));
  EXPECT_EQ(p.options->json_path, "out.json");
  EXPECT_FALSE(parse_options({"--url", "ws://127.0.0.1:5/ws", "--users", "20000"}).options);
  EXPECT_FALSE(parse_options({"--url", "ws://127.0.0.1:5/ws", "--rate", "0"}).options);
  EXPECT_FALSE(parse_options({"--users", "5"}).options);
}

TEST(Metrics, ParsesPrometheusText) {
  auto m = parse_metrics(
      "# HELP x y\n# TYPE x counter\nembody_tick_overruns_total 3\nprocess_cpu_seconds_total 12.5\n"
      "embody_errors_total{code=\"pose_rate\"} 2\nembody_errors_total{code=\"bad_json\"} 5\n"
      "embody_tick_duration_seconds_bucket{le=\"+Inf\"} 9\n");
  EXPECT_EQ(metric(m, "embody_tick_overruns_total"), 3);
  EXPECT_EQ(metric(m, "process_cpu_seconds_total"), 12.5);
  EXPECT_EQ(metric_sum(m, "embody_errors_total"), 7);
  EXPECT_EQ(metric(m, "embody_tick_duration_seconds_bucket{le=\"+Inf\"}"), 9);
  EXPECT_EQ(metric(m, "absent", -1), -1);
}

TEST(Report, MissedCountsTickGapsAndSkippedPeriods) {
  SimUser u;
  u.welcomed = true;
  u.received = 70;
  u.first_tick = 10;
  u.last_tick = 81;  // 72 ticks, 2 missing
  u.first_ns = 0;
  u.last_ns = 71 * 1'000'000'000LL / 72;
  Missed m = missed_of(u, 72, 1, true);
  EXPECT_EQ(m.expected, 72u);
  EXPECT_EQ(m.received, 70u);
  // The server skipped deadlines (tick numbers contiguous, but the time says 72 periods passed).
  u.last_tick = 79;
  m = missed_of(u, 72, 1, true);
  EXPECT_EQ(m.expected, 72u);
  // A user that got nothing misses the whole window.
  u.received = 0;
  EXPECT_EQ(missed_of(u, 72, 2, true).expected, 144u);
}

TEST(LatencyHistogram, Percentiles) {
  LatencyHistogram h;
  for (int i = 1; i <= 1000; ++i) h.record(i * 10'000LL);  // 0.01 .. 10 ms
  EXPECT_NEAR(h.percentile_ms(0.5), 5.0, 0.011);
  EXPECT_NEAR(h.percentile_ms(0.99), 9.9, 0.011);
  EXPECT_NEAR(h.max_ms(), 10.0, 1e-9);
  EXPECT_EQ(h.count(), 1000u);
  // Seconds of queueing land in the coarse buckets, not in an overflow.
  h.record(5'000'000'000LL);
  EXPECT_NEAR(h.percentile_ms(1.0), 5000.0, 10.01);
  EXPECT_NEAR(h.max_ms(), 5000.0, 1e-9);
}


TEST(SimSmoke, FiftyUsersInTwoRoomsForFiveSeconds) {
  test::ServerProcess server({"--log-level", "info"});
  const auto dir = std::filesystem::temp_directory_path() / ("embody_sim_smoke_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto json = dir / "report.json";
  const auto log = dir / "sim.log";
  const int rc = test::run_program({(test::binary_dir() / "bin" / "embody-sim").string(), "--url",
                      "ws://127.0.0.1:" + std::to_string(server.port()) + "/ws", "--users", "50", "--rooms", "2",
                      "--rate", "72", "--duration", "5", "--ramp", "1", "--settle", "0.5", "--json", json.string()},
                     log);
  ASSERT_TRUE(std::filesystem::exists(json)) << "embody-sim exited " << rc << ":\n" << test::slurp(log);
  const auto r = nlohmann::json::parse(test::slurp(json));
  const std::string context = "report:\n" + r.dump(2) + "\nserver log:\n" + server.log();
  EXPECT_EQ(rc, 0) << context;
  EXPECT_EQ(r["users"], 50) << context;
  EXPECT_EQ(r["connected"], 50) << context;
  EXPECT_EQ(r["users_without_snapshots"], 0) << context;
  EXPECT_GT(r["snapshots_received"].get<double>(), 0) << context;
  EXPECT_EQ(r["errors"], 0) << context;
  EXPECT_EQ(r["disconnects"], 0) << context;
  EXPECT_EQ(r["snapshots_missing_self"], 0) << context;
  EXPECT_GT(r["latency_ms"]["samples"].get<double>(), 0) << context;
  EXPECT_FALSE(r["server"]["cpu_seconds"].is_null()) << context;
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

// --hands: users ask for the extension and send 128-byte frames; the server takes every one (no
// error) and their snapshots, extended, scan as valid with their own entries found.
TEST(SimSmoke, HandsUsersSendHandsBlocks) {
  test::ServerProcess server({"--log-level", "info"});
  const auto dir = std::filesystem::temp_directory_path() / ("embody_sim_hands_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto json = dir / "report.json";
  const auto log = dir / "sim.log";
  const int rc = test::run_program({(test::binary_dir() / "bin" / "embody-sim").string(), "--url",
                      "ws://127.0.0.1:" + std::to_string(server.port()) + "/ws", "--users", "10", "--rooms", "1",
                      "--rate", "72", "--duration", "2", "--ramp", "0.5", "--settle", "0.5", "--hands", "--json",
                      json.string()},
                     log);
  ASSERT_TRUE(std::filesystem::exists(json)) << "embody-sim exited " << rc << ":\n" << test::slurp(log);
  const auto r = nlohmann::json::parse(test::slurp(json));
  const std::string context = "report:\n" + r.dump(2) + "\nserver log:\n" + server.log();
  EXPECT_EQ(rc, 0) << context;
  EXPECT_EQ(r["connected"], 10) << context;
  EXPECT_EQ(r["users_without_snapshots"], 0) << context;
  EXPECT_GT(r["snapshots_received"].get<double>(), 0) << context;
  EXPECT_EQ(r["errors"], 0) << context;
  EXPECT_EQ(r["disconnects"], 0) << context;
  EXPECT_EQ(r["snapshots_missing_self"], 0) << context;
  EXPECT_GT(r["latency_ms"]["samples"].get<double>(), 0) << context;  // acks of 128-byte frames
  EXPECT_EQ(r["server"]["errors"], 0) << context;  // not one frame refused (pose_invalid, ...)
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

// --talkers: a quarter of 12 users talk; every other member of the talker's room hears each of its
// frames (the server's count of records written to listeners matches), and no one hears itself.
TEST(SimSmoke, TalkersAreHeardByTheirRoomOnly) {
  test::ServerProcess server({"--log-level", "info"});
  const auto dir = std::filesystem::temp_directory_path() / ("embody_sim_voice_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto json = dir / "report.json";
  const auto log = dir / "sim.log";
  const int rc = test::run_program({(test::binary_dir() / "bin" / "embody-sim").string(), "--url",
                      "ws://127.0.0.1:" + std::to_string(server.port()) + "/ws", "--users", "12", "--rooms", "2",
                      "--rate", "72", "--duration", "2", "--ramp", "0.5", "--settle", "0.5", "--talkers", "0.25",
                      "--json", json.string()},
                     log);
  ASSERT_TRUE(std::filesystem::exists(json)) << "embody-sim exited " << rc << ":\n" << test::slurp(log);
  const auto r = nlohmann::json::parse(test::slurp(json));
  const std::string context = "report:\n" + r.dump(2) + "\nserver log:\n" + server.log();
  EXPECT_EQ(rc, 0) << context;
  EXPECT_EQ(r["errors"], 0) << context;
  ASSERT_TRUE(r.contains("voice")) << context;
  const auto& v = r["voice"];
  EXPECT_EQ(v["own_records_heard"], 0) << context;
  // 3 talkers at 50 frames a second over about 3.5 s, each heard by the 5 others of its room.
  const double sent = v["frames_sent"].get<double>();
  EXPECT_GT(sent, 3 * 50 * 2.5) << context;
  EXPECT_GT(v["records_heard"].get<double>(), 5 * sent * 0.9) << context;
  EXPECT_LE(v["records_heard"].get<double>(), 5 * sent) << context;
  EXPECT_GT(v["latency_ms"]["samples"].get<double>(), 0) << context;
  // The server's view of the window: 5 listeners per frame.
  const auto& s = r["server"];
  EXPECT_NEAR(s["voice_relayed"].get<double>(), 5 * s["voice_received"].get<double>(),
              0.1 * s["voice_relayed"].get<double>() + 15) << context;
  EXPECT_EQ(s["voice_dropped"], 0) << context;
  EXPECT_EQ(s["errors"], 0) << context;
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

TEST(SimOptions, TalkersAreSpreadEvenly) {
  auto p = parse_options({"--url", "ws://127.0.0.1:9/ws", "--talkers", "0.25"});
  ASSERT_TRUE(p.options);
  EXPECT_DOUBLE_EQ(p.options->talkers, 0.25);
  EXPECT_FALSE(parse_options({"--url", "ws://127.0.0.1:9/ws", "--talkers", "1.5"}).options);
  EXPECT_FALSE(parse_options({"--url", "ws://127.0.0.1:9/ws", "--talkers", "-0.1"}).options);
  size_t talkers = 0, in_first_eight = 0;
  for (size_t i = 0; i < 500; ++i) {
    talkers += is_talker(i, 0.25);
    in_first_eight += i < 8 && is_talker(i, 0.25);
  }
  EXPECT_EQ(talkers, 125u);
  EXPECT_EQ(in_first_eight, 2u);
  EXPECT_FALSE(is_talker(0, 0.0));
  EXPECT_TRUE(is_talker(7, 1.0));
}

TEST(SimOptions, HandsFlag) {
  auto p = parse_options({"--url", "ws://127.0.0.1:9/ws", "--hands"});
  ASSERT_TRUE(p.options);
  EXPECT_TRUE(p.options->hands);
  EXPECT_FALSE(parse_options({"--url", "ws://127.0.0.1:9/ws"}).options->hands);
}

}  // namespace
}  // namespace embody::sim
