// chaos_smoke (ctest): a real embody-server on an ephemeral port (with a real redis-server as its
// cluster directory when one is installed) and embody-sim --chaos for 20 s with a fixed seed. The
// run must end by itself, make its checks, and find nothing. Also: the same tool with only
// well-behaved users must find nothing on any server (the tool's own false-positive check).
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <fstream>
#include <iostream>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "redis_process.hpp"
#include "server_process.hpp"
#include "run_program.hpp"
#include "test_paths.hpp"

extern char** environ;

namespace embody::test {
namespace {


// Runs the chaos mode against a fresh server; returns its report (and exit code in `rc`).
nlohmann::json run_chaos(std::vector<std::string> extra, int& rc, std::string& context) {
  std::unique_ptr<RedisProcess> redis;
  std::vector<std::string> server_args = {"--log-level", "info"};
  if (redis_available()) {
    redis = std::make_unique<RedisProcess>();
    server_args.insert(server_args.end(), {"--redis", redis->address(), "--node-id", "chaos-a", "--lease-ms", "1000"});
  }
  ServerProcess server(server_args);
  const auto dir = std::filesystem::temp_directory_path() / ("embody_chaos_smoke_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto json = dir / "report.json";
  const auto log = dir / "chaos.log";
  std::vector<std::string> argv = {(binary_dir() / "bin" / "embody-sim").string(), "--chaos", "20",
                                   "--url", "ws://127.0.0.1:" + std::to_string(server.port()) + "/ws",
                                   "--seed", "13", "--server-pid", std::to_string(server.pid()),
                                   "--json", json.string()};
  if (redis) argv.insert(argv.end(), {"--redis", redis->address(), "--lease-ms", "1000"});
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // A sanitizer build's server holds freed memory in quarantine: leaks are LeakSanitizer's to
  // find at its exit (ServerProcess fails the test on its report), not the resident size's.
  argv.insert(argv.end(), {"--memory-slack-mb", "320"});
#endif
  argv.insert(argv.end(), extra.begin(), extra.end());
  rc = run_program(argv, log);
  context = "embody-sim exited " + std::to_string(rc) + "; its log:\n" + slurp(log);
  nlohmann::json r;
  if (std::filesystem::exists(json)) r = nlohmann::json::parse(slurp(json), nullptr, false);
  const std::string server_log = server.log();
  context += "\nserver log (last 4 KB):\n" + server_log.substr(server_log.size() > 4096 ? server_log.size() - 4096 : 0);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return r;
}

// The expectations of a clean run; the simulator's and the server's logs are printed once when
// any of them fails.
void expect_clean(const nlohmann::json& r, int rc, const std::string& context) {
  ASSERT_TRUE(r.is_object()) << context;
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(r["findings_count"], 0);
  EXPECT_GE(r["checkpoints"].get<int>(), 2);  // one mid-run, one at the end
  EXPECT_GT(r["checks"].value("metrics", 0), 0);
  EXPECT_GT(r["checks"].value("members", 0), 0);
  EXPECT_GT(r["checks"].value("healthz", 0), 10);
  EXPECT_GT(r["checks"].value("memory", 0), 0);
  EXPECT_GT(r["operations"]["welcome"].get<int>(), 0);
  EXPECT_GT(r["operations"]["snapshot_decoded"].get<int>(), 0);
}

TEST(ChaosSmoke, TwentySecondsOfEveryKindFindNothing) {
  int rc = 0;
  std::string context;
  const auto r = run_chaos({}, rc, context);
  expect_clean(r, rc, context);
  if (r.is_object()) {
    EXPECT_GT(r["operations"]["set_avatar"].get<int>(), 0);
    EXPECT_GT(r["operations"]["stall"].get<int>(), 0);
    EXPECT_GT(r["operations"]["half_frame"].get<int>() + r["operations"]["half_upgrade"].get<int>(), 0);
  }
  if (HasFailure()) std::cerr << context << "\n";
}

TEST(ChaosSmoke, OnlyWellBehavedUsersFindNothing) {
  int rc = 0;
  std::string context;
  const auto r = run_chaos({"--chaos-only", "well_behaved,room_changer", "--chaos-users", "8"}, rc, context);
  expect_clean(r, rc, context);
  if (HasFailure()) std::cerr << context << "\n";
}

}  // namespace
}  // namespace embody::test
