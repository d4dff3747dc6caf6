// The avatar worker (issue 26) as real processes: the real embody-avatar-worker loads a bundled
// avatar and its answer survives the server's checks; its sandbox holds (no file opens, no
// descriptor or secret of the server's reaches it); and the server's client turns each way a
// worker can go wrong (a crash, a hang, a spin, a memory blow-up, garbage, a flood) into a
// refusal that says which, within its deadline. The misbehaving workers are small shell scripts:
// real processes doing what a worker a file had taken over could do.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include <cstring>
#include <nlohmann/json.hpp>

#include "avatars/avatar_worker_client.hpp"
#include "test_paths.hpp"
#include "upload_helpers.hpp"
#include "worker/worker_format.hpp"

namespace embody::server {
namespace {

namespace fs = std::filesystem;
using worker::WorkerAnswer;
using worker::WorkerRequest;

std::vector<uint8_t> file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

using test::base64;  // upload_helpers.hpp

WorkerRequest load_request(const fs::path& file) {
  WorkerRequest r;
  r.name = file.filename().string();
  r.bytes = file_bytes(file);
  return r;
}

WorkerSettings real_worker() {
  WorkerSettings s;
  s.program = test::binary_dir() / "bin" / "embody-avatar-worker";
  return s;
}

class AvatarWorkerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("embody_worker_test_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // A worker that is this shell script (after reading its stdin to the end, unless it says not to).
  WorkerSettings script(const std::string& body) {
    const fs::path path = dir_ / "worker.sh";
    std::ofstream(path) << "#!/bin/sh\n" << body << "\n";
    fs::permissions(path, fs::perms::owner_all);
    WorkerSettings s;
    s.program = path;
    return s;
  }
  fs::path dir_;
};

TEST_F(AvatarWorkerTest, TheRealWorkerLoadsABundledAvatarAndItsAnswerPassesTheChecks) {
  AvatarWorkerClient client(real_worker());
  const WorkerRun run = client.run(load_request(test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
  ASSERT_EQ(run.status, WorkerRun::Status::answered) << refusal_message(run, client.settings());
  ASSERT_EQ(run.answer->outcome, WorkerAnswer::Outcome::loaded) << run.answer->reason;
  EXPECT_TRUE(run.answer->humanoid.humanoid);
  EXPECT_GT(run.answer->skeleton.nodes.size(), 20u);
  EXPECT_GT(run.answer->skeleton.height, 1.0f);
  EXPECT_GT(run.peak_resident_bytes, 0u);
  std::printf("knight: %.0f ms, peak resident %zu KB\n", run.seconds * 1000, run.peak_resident_bytes >> 10);
}

TEST_F(AvatarWorkerTest, ARefusalIsAnAnswerNamingWhatIsWrong) {
  AvatarWorkerClient client(real_worker());
  WorkerRequest r;
  r.name = "the upload";
  const std::string text = R"({"asset": {"version": "2.0"}, "nodes": [{"children": [0]}]})";
  r.bytes.assign(text.begin(), text.end());
  const WorkerRun run = client.run(r);
  ASSERT_EQ(run.status, WorkerRun::Status::answered) << refusal_message(run, client.settings());
  EXPECT_EQ(run.answer->outcome, WorkerAnswer::Outcome::bad_model);
  EXPECT_NE(run.answer->reason.find("the upload"), std::string::npos) << run.answer->reason;
}

TEST_F(AvatarWorkerTest, TheSandboxRefusesEveryFileOpen) {
  AvatarWorkerClient client(real_worker());
  const WorkerRun probe = client.probe();
  ASSERT_EQ(probe.status, WorkerRun::Status::answered) << refusal_message(probe, client.settings());
  const auto& s = probe.answer->sandbox;
  std::printf("sandbox: memory %d cpu %d no_files %d landlock %d seccomp %d (%s)\n", s.memory_limit, s.cpu_limit, s.no_files,
              s.landlock, s.seccomp, s.note.c_str());
  EXPECT_TRUE(s.cpu_limit);
  EXPECT_TRUE(s.no_files);
#if defined(__x86_64__) || defined(__aarch64__)
  EXPECT_TRUE(s.seccomp) << s.note;
#endif
  // A sanitizer build's worker may open files for the sanitizers' own reports (sandbox.cpp).
  if (s.note.find("sanitizer build") != std::string::npos) GTEST_SKIP() << s.note;
  EXPECT_EQ(probe.answer->reason.find("let this process open"), std::string::npos) << probe.answer->reason;
}

TEST_F(AvatarWorkerTest, NoDescriptorAndNoSecretOfTheServerReachesTheWorker) {
  const fs::path secret_file = dir_ / "held-open";
  const int held = open(secret_file.c_str(), O_CREAT | O_RDWR, 0600);  // no O_CLOEXEC: inherited unless closed
  ASSERT_GE(held, 3);
  setenv("EMBODY_AUTH_SECRET", "do-not-leak", 1);
  const fs::path seen = dir_ / "seen";
  AvatarWorkerClient client(script("cat >/dev/null; ls /proc/$$/fd > " + seen.string() + ".fd; env > " + seen.string() +
                                   ".env; echo '{}'"));
  client.run(load_request(test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
  unsetenv("EMBODY_AUTH_SECRET");
  close(held);
  std::ifstream fds(seen.string() + ".fd"), env(seen.string() + ".env");
  std::stringstream fd_list, env_list;
  fd_list << fds.rdbuf();
  env_list << env.rdbuf();
  // The shell's: 0, 1, 2 and those it opens for itself (dash keeps its script at 10 and up).
  const std::string listed = "\n" + fd_list.str();
  EXPECT_EQ(listed.find("\n" + std::to_string(held) + "\n"), std::string::npos) << "descriptors: " << fd_list.str();
  for (const char* fd : {"\n0\n", "\n1\n", "\n2\n"}) EXPECT_NE(listed.find(fd), std::string::npos) << fd_list.str();
  EXPECT_EQ(env_list.str().find("do-not-leak"), std::string::npos) << env_list.str();
}

TEST_F(AvatarWorkerTest, ACrashIsRefusedWithItsSignal) {
  AvatarWorkerClient client(script("cat >/dev/null; kill -SEGV $$"));
  const WorkerRun run = client.run(load_request(test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
  EXPECT_EQ(run.status, WorkerRun::Status::crashed);
  EXPECT_NE(run.detail.find("signal 11"), std::string::npos) << run.detail;
  EXPECT_NE(refusal_message(run, client.settings()).find("crashed"), std::string::npos);
}

TEST_F(AvatarWorkerTest, AWorkerThatHangsIsKilledAtItsDeadline) {
  WorkerSettings s = script("sleep 30");  // does not even read its stdin
  s.wall_seconds = 1;
  AvatarWorkerClient client(s);
  const WorkerRun run = client.run(load_request(test::source_dir() / "assets" / "avatars" / "quaternius_adventurer.glb"));
  EXPECT_EQ(run.status, WorkerRun::Status::wall_time);
  EXPECT_LT(run.seconds, 5.0);
}

TEST_F(AvatarWorkerTest, AWorkerThatSpinsIsStoppedAtItsCpuLimit) {
  WorkerSettings s = script("cat >/dev/null; while :; do :; done");
  s.cpu_seconds = 1;
  s.wall_seconds = 20;
  AvatarWorkerClient client(s);
  const WorkerRun run = client.run(load_request(test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
  EXPECT_EQ(run.status, WorkerRun::Status::cpu_time) << status_name(run.status) << " " << run.detail;
  EXPECT_LT(run.seconds, 10.0);
}

TEST_F(AvatarWorkerTest, GarbageAndFloodsAreRefusedAnswers) {
  {
    AvatarWorkerClient client(script("cat >/dev/null; echo '{\"outcome\": \"loaded\", \"reason\": \"\"}'"));
    const WorkerRun run = client.run(load_request(test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
    EXPECT_EQ(run.status, WorkerRun::Status::bad_answer);
    EXPECT_FALSE(run.detail.empty());
  }
  {
    WorkerSettings s = script("cat >/dev/null; yes '[[[[[[[[[[[[[[[['");
    s.max_answer_bytes = 1 << 20;
    AvatarWorkerClient client(s);
    const WorkerRun run = client.run(load_request(test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
    EXPECT_EQ(run.status, WorkerRun::Status::bad_answer);
    EXPECT_NE(run.detail.find("over"), std::string::npos) << run.detail;
  }
}

TEST_F(AvatarWorkerTest, AFileOverTheMemoryLimitIsRefusedAsSuch) {
  // A real avatar (the adventurer, 1.2 MB) carrying an unused 16 MB buffer as a data: URI: the
  // loader decodes it, so the worker needs several times that, more than the 40 MB it is given.
  // The same file with the default limit loads.
  const auto bytes = file_bytes(test::source_dir() / "assets" / "avatars" / "quaternius_adventurer.glb");
  uint32_t json_length;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  auto doc = nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + json_length);
  uint32_t bin_length;
  std::memcpy(&bin_length, bytes.data() + 20 + json_length, 4);
  const std::string bin(reinterpret_cast<const char*>(bytes.data()) + 28 + json_length, bin_length);
  doc["buffers"][0] = {{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}};
  doc["buffers"].push_back({{"byteLength", 16u << 20}, {"uri", "data:application/octet-stream;base64," + base64(std::string(16u << 20, 'x'))}});
  const std::string text = doc.dump();
  WorkerRequest r;
  r.name = "padded.gltf";
  r.bytes.assign(text.begin(), text.end());
  r.limits.max_bytes = 64u << 20;
  WorkerSettings s = real_worker();
  s.memory_bytes = 40u << 20;
  const WorkerRun small = AvatarWorkerClient(s).run(r);
  const WorkerRun ample = AvatarWorkerClient(real_worker()).run(r);
  std::printf("%zu-byte file with 40 MB: %s, peak resident %zu KB; with %zu MB: %s, peak resident %zu KB\n", r.bytes.size(),
              status_name(small.status), small.peak_resident_bytes >> 10, real_worker().memory_bytes >> 20,
              status_name(ample.status), ample.peak_resident_bytes >> 10);
  EXPECT_EQ(small.status, WorkerRun::Status::memory) << status_name(small.status) << " " << small.detail;
  EXPECT_NE(refusal_message(small, s).find("memory limit (40 MB)"), std::string::npos);
  ASSERT_EQ(ample.status, WorkerRun::Status::answered) << refusal_message(ample, real_worker());
  EXPECT_EQ(ample.answer->outcome, WorkerAnswer::Outcome::loaded) << ample.answer->reason;
}

TEST_F(AvatarWorkerTest, AMissingProgramIsUnavailable) {
  WorkerSettings s;
  s.program = dir_ / "no-such-worker";
  AvatarWorkerClient client(s);
  const WorkerRun run = client.run(load_request(test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
  EXPECT_EQ(run.status, WorkerRun::Status::unavailable);
}

}  // namespace
}  // namespace embody::server
