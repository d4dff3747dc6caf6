// A stranger's avatar file cannot hurt the server (issue 26), against a real embody-server: each
// file that killed it or read its disk before is refused with 422 and a code while another user
// in a room keeps receiving every snapshot; a worker that crashes is one refusal, counted; hostile
// files among the bundled avatars are refused at start and the good ones served.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>
#include <thread>

#include <embody/protocol/pose_frame.hpp>
#include "client_helpers.hpp"
#include "server_process.hpp"
#include "test_messages.hpp"
#include "upload_helpers.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

// A .gltf whose JSON nests `depth` arrays deep inside "extras" (40 KB for 20,000).
std::string deep_gltf(size_t depth) {
  return R"({"asset": {"version": "2.0"}, "extras": )" + std::string(depth, '[') + std::string(depth, ']') + "}";
}

// The knight with one more buffer and accessor, changed by `change` (a stranger's edit).
std::string knight_with(const std::function<void(json&)>& change) {
  const std::string glb = read_bytes(source_dir() / "assets" / "avatars" / "kaykit_knight.glb");
  uint32_t json_length;
  std::memcpy(&json_length, glb.data() + 12, 4);
  json doc = json::parse(glb.substr(20, json_length));
  uint32_t bin_length;
  std::memcpy(&bin_length, glb.data() + 20 + json_length, 4);
  const std::string bin = glb.substr(28 + json_length, bin_length);
  doc["buffers"][0] = {{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}};
  change(doc);
  return doc.dump();
}

// A user in a room, receiving snapshots on a thread of its own for the test's length: it counts
// what it gets, and whether it was ever cut off.
class Watcher {
 public:
  explicit Watcher(uint16_t port) {
    join(client_, port, "watcher", "busy-room");
    client_.send_binary(protocol::encode_pose(standing_pose(1)));
    start_ = std::chrono::steady_clock::now();
    thread_ = std::thread([this] {
      while (!stop_) {
        if (auto m = client_.read(200ms); m && m->binary) ++snapshots_;
        if (client_.closed()) break;
      }
    });
  }
  ~Watcher() { finish(); }
  void finish() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  int snapshots() const { return snapshots_; }
  double seconds() const { return seconds_; }
  bool closed() { return client_.closed(); }

 private:
  WsClient client_;
  std::atomic<bool> stop_{false};
  std::atomic<int> snapshots_{0};
  std::chrono::steady_clock::time_point start_;
  double seconds_ = 0;
  std::thread thread_;
};

void expect_refused(const HttpResult& r, const std::string& what) {
  EXPECT_EQ(r.status, 422) << what << ": " << r.body;
  EXPECT_EQ(code_of(r), "bad_model") << what << ": " << r.body;
}

TEST(HostileUploadTest, JsonNested20000DeepIsRefusedAndNoOneElseNotices) {
  ServerProcess server({"--uploads-per-minute", "1000"});
  Watcher watcher(server.port());
  for (size_t depth : {20000u, 200000u}) expect_refused(upload(server.port(), deep_gltf(depth), "model/gltf+json"), "deep JSON");
  const HttpResult good = upload(server.port(), read_bytes(source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
  watcher.finish();
  EXPECT_LT(good.status, 300) << good.body;
  EXPECT_FALSE(watcher.closed());
  // 72 Hz: a room that never stalled got nearly every tick's snapshot.
  EXPECT_GT(watcher.snapshots(), watcher.seconds() * 72 * 0.8) << watcher.snapshots() << " in " << watcher.seconds() << " s";
}

TEST(HostileUploadTest, CountsAndOffsetsThatWrapAroundAreRefused) {
  ServerProcess server({"--uploads-per-minute", "1000"});
  Watcher watcher(server.port());
  const std::vector<std::pair<std::string, std::function<void(json&)>>> edits = {
      {"count 2^64-1", [](json& d) { d["accessors"][0]["count"] = 18446744073709551615ull; }},
      {"count 2^60", [](json& d) { d["accessors"][0]["count"] = 1ull << 60; }},
      {"byteOffset 2^64-16", [](json& d) { d["bufferViews"][0]["byteOffset"] = 18446744073709551600ull; }},
      {"byteOffset 2^60", [](json& d) { d["bufferViews"][0]["byteOffset"] = 1ull << 60; }},
      {"accessor byteOffset 2^63", [](json& d) { d["accessors"][0]["byteOffset"] = 1ull << 63; }},
      {"byteStride 2^40", [](json& d) { d["bufferViews"][0]["byteStride"] = 1ull << 40; }},
  };
  for (const auto& [what, edit] : edits) expect_refused(upload(server.port(), knight_with(edit), "model/gltf+json"), what);
  watcher.finish();
  EXPECT_FALSE(watcher.closed());
  EXPECT_GT(watcher.snapshots(), watcher.seconds() * 72 * 0.8);
}

// A buffer naming a file of the server's: the upload is refused the same way whether the file
// exists or not, and its bytes never load (the old server read it and said how large it was).
TEST(HostileUploadTest, AUriNamingAServerFileIsNeverRead) {
  ServerProcess server({"--uploads-per-minute", "1000"});
  const fs::path secret = fs::temp_directory_path() / ("embody_secret_" + std::to_string(getpid()) + ".bin");
  std::ofstream(secret, std::ios::binary) << std::string(4096, 's');
  auto with_uri = [&](const std::string& uri) {
    return knight_with([&](json& d) {
      d["buffers"].push_back({{"byteLength", 4096}, {"uri", uri}});
      d["bufferViews"].push_back({{"buffer", d["buffers"].size() - 1}, {"byteLength", 4096}});
    });
  };
  for (const std::string& uri : {secret.string(), "file://" + secret.string(), "../../../../../../.." + secret.string(),
                                 secret.filename().string()}) {
    const HttpResult there = upload(server.port(), with_uri(uri), "model/gltf+json");
    const HttpResult absent = upload(server.port(), with_uri(uri + ".absent"), "model/gltf+json");
    expect_refused(there, uri);
    expect_refused(absent, uri + ".absent");
    std::string said = json::parse(there.body, nullptr, false).value("message", "");
    std::string said_absent = json::parse(absent.body, nullptr, false).value("message", "");
    // The same words but for the name.
    for (std::string* m : {&said, &said_absent})
      for (size_t at; (at = m->find(uri)) != std::string::npos;) m->erase(at, uri.size() + (m == &said_absent ? 7 : 0));
    EXPECT_EQ(said, said_absent) << uri;
    EXPECT_EQ(there.body.find("4096 bytes"), std::string::npos) << there.body;
  }
  fs::remove(secret);
}

// The worker a file crashes: a script that passes every request on to the real worker but
// crashes on the one whose bytes carry a mark (the crash is the test's; what the server does
// about it is what is tested).
TEST(HostileUploadTest, AWorkerThatCrashesIsOneRefusalCounted) {
  const fs::path dir = fs::temp_directory_path() / ("embody_crashing_worker_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path script = dir / "worker.sh";
  std::ofstream(script) << "#!/bin/sh\nf=$(mktemp)\ncat > \"$f\"\nif grep -q CRASH-HERE \"$f\"; then rm -f \"$f\"; kill -SEGV $$; fi\n"
                        << "exec " << (binary_dir() / "bin" / "embody-avatar-worker").string() << " \"$@\" < \"$f\"\n";
  fs::permissions(script, fs::perms::owner_all);
  ServerProcess server({"--uploads-per-minute", "1000", "--avatar-worker", script.string()});
  Watcher watcher(server.port());
  const HttpResult crashed = upload(server.port(), knight_with([](json& d) { d["extras"] = "CRASH-HERE"; }), "model/gltf+json");
  const HttpResult fine = upload(server.port(), read_bytes(source_dir() / "assets" / "avatars" / "kaykit_knight.glb"));
  watcher.finish();
  expect_refused(crashed, "crashing worker");
  EXPECT_EQ(json::parse(crashed.body).value("failure", ""), "crashed") << crashed.body;
  EXPECT_NE(crashed.body.find("crashed the avatar loader (signal 11"), std::string::npos) << crashed.body;
  EXPECT_LT(fine.status, 300) << fine.body;
  EXPECT_FALSE(watcher.closed());
  const HttpResult metrics = http_get(server.port(), "/metrics");
  EXPECT_NE(metrics.body.find("embody_avatar_worker_runs_total{result=\"crashed\"} 1"), std::string::npos);
  fs::remove_all(dir);
}

TEST(HostileUploadTest, HostileFilesAmongTheBundledOnesAreRefusedAtStart) {
  const fs::path assets = fs::temp_directory_path() / ("embody_hostile_assets_" + std::to_string(getpid()));
  fs::create_directories(assets / "avatars");
  fs::create_symlink(source_dir() / "assets" / "web", assets / "web");
  fs::copy_file(source_dir() / "assets" / "avatars" / "kaykit_knight.glb", assets / "avatars" / "kaykit_knight.glb");
  std::ofstream(assets / "avatars" / "deep.gltf") << deep_gltf(20000);
  std::ofstream(assets / "avatars" / "wrapped.gltf") << knight_with([](json& d) { d["accessors"][0]["count"] = 1ull << 60; });
  // A bundled .gltf naming a file outside its folder.
  std::ofstream(assets / "avatars" / "outside.gltf") << knight_with([](json& d) {
    d["buffers"].push_back({{"byteLength", 16}, {"uri", "../../../../../../etc/hostname"}});
  });
  ServerProcess server({"--assets", assets.string()});
  const json catalog = json::parse(http_get(server.port(), "/api/avatars").body);
  std::vector<std::string> ids;
  for (const auto& a : catalog) ids.push_back(a["id"]);
  EXPECT_EQ(ids, std::vector<std::string>{"kaykit_knight"});
  const std::string log = server.log();
  for (const char* name : {"deep.gltf", "wrapped.gltf", "outside.gltf"})
    EXPECT_NE(log.find(std::string("avatar refused: ") + (assets / "avatars" / name).string()), std::string::npos) << name << "\n"
                                                                                                                 << log;
  fs::remove_all(assets);
}

// A name an uploader chose goes into the log: with --log-format json each line stays one JSON
// object (the old logger wrote the quote and the backslash as they were).
TEST(HostileUploadTest, AnUploadersNameCannotBreakAJsonLogLine) {
  ServerProcess server({"--log-format", "json"});
  const HttpResult r = upload(server.port(), read_bytes(source_dir() / "assets" / "avatars" / "kaykit_knight.glb"),
                              "model/gltf-binary", "?name=a%22b%5Cc%7D%22%2C%22level%22%3A%22x");
  ASSERT_EQ(r.status, 201) << r.body;
  std::istringstream lines(server.log());
  int objects = 0;
  bool named = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("{\"time\"", 0) != 0) continue;
    const json j = json::parse(line, nullptr, false);
    EXPECT_TRUE(j.is_object()) << line;
    if (!j.is_object()) continue;
    ++objects;
    EXPECT_NE(j.value("level", ""), "x") << line;
    named |= j.value("msg", "").find("a\"b\\c}\",\"level\":\"x") != std::string::npos;
  }
  EXPECT_GT(objects, 5);
  EXPECT_TRUE(named) << server.log();
}

// The server's resident memory, kB (VmRSS or VmHWM of /proc/<pid>/status).
long resident_kb(pid_t pid, const char* field = "VmRSS:") {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string key; in >> key;) {
    if (key == field) {
      long kb = 0;
      in >> kb;
      return kb;
    }
    in.ignore(1 << 20, '\n');
  }
  return 0;
}

// Sanitizer builds keep shadow memory and a quarantine of freed blocks: the same work takes
// several times the memory.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr long kMemoryFactor = 4;
#else
constexpr long kMemoryFactor = 1;
#endif

// Every file of the hostile corpus (tests/hostile/make_hostile.py, made at build time) uploaded
// while a user in a room receives snapshots: each is answered within the worker's deadline, the
// refused ones with a 4xx and a code, the harmless ones loaded (or refused as no humanoid); the
// room misses nothing; the server's resident memory stays under 150 MB (the old server went
// from 10 MB to 270 MB on one 0.9 MB file of 300,000 nodes).
TEST(HostileUploadTest, TheHostileCorpusIsRefusedWhileARoomIsServed) {
  const fs::path corpus = binary_dir() / "tests" / "hostile" / "corpus";
  std::ifstream manifest_file(corpus / "manifest.json");
  ASSERT_TRUE(manifest_file) << "no hostile corpus at " << corpus << " (the hostile_corpus target makes it)";
  const json manifest = json::parse(manifest_file);
  ServerProcess server({"--uploads-per-minute", "100000", "--max-uploads", "10000"});
  const long rss_start = resident_kb(server.pid());
  Watcher watcher(server.port());
  long rss_most = rss_start;
  double slowest = 0;
  std::string slowest_file;
  int refused = 0, loaded = 0;
  for (const auto& entry : manifest["files"]) {
    const std::string file = entry["file"];
    const auto start = std::chrono::steady_clock::now();
    const HttpResult r = upload(server.port(), read_bytes(corpus / file), "application/octet-stream");
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (seconds > slowest) slowest = seconds, slowest_file = file;
    rss_most = std::max(rss_most, resident_kb(server.pid()));
    EXPECT_LT(seconds, 22.0) << file << ": past the worker's deadline (21 s)";
    if (entry["expect"] == "refused") {
      ++refused;
      EXPECT_GE(r.status, 400) << file << ": " << r.body.substr(0, 300);
      EXPECT_LT(r.status, 500) << file << ": " << r.body.substr(0, 300);
      EXPECT_EQ(code_of(r).find("(no code"), std::string::npos) << file << ": " << r.body.substr(0, 300);
    } else {
      ++loaded;
      EXPECT_TRUE(r.status < 300 || code_of(r) == "not_humanoid") << file << ": " << r.body.substr(0, 300);
    }
  }
  watcher.finish();
  const long rss_peak = resident_kb(server.pid(), "VmHWM:");
  std::printf("hostile corpus: %d refused, %d harmless; slowest answer %.0f ms (%s); server resident %ld kB at start, "
              "%ld kB at most between uploads, peak %ld kB; watcher %d snapshots in %.1f s\n",
              refused, loaded, slowest * 1000, slowest_file.c_str(), rss_start, rss_most, rss_peak, watcher.snapshots(),
              watcher.seconds());
  EXPECT_LT(rss_peak, 150 * 1024 * kMemoryFactor);
  EXPECT_FALSE(watcher.closed());
  EXPECT_GT(watcher.snapshots(), watcher.seconds() * 72 * 0.8) << watcher.snapshots() << " in " << watcher.seconds() << " s";
}

// The Khronos glTF-Validator's own test assets (Apache-2.0, in the shared corpus): every one
// uploaded is answered, accepted or refused with a code, and the server serves on.
TEST(HostileUploadTest, TheValidatorsAssetsAreEachAnswered) {
  auto corpus = corpus_dir();
  if (!corpus) GTEST_SKIP() << corpus_missing_message();
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(*corpus / "gltf-validator"))
    if (e.is_regular_file() && (e.path().extension() == ".gltf" || e.path().extension() == ".glb")) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GT(files.size(), 300u);
  ServerProcess server({"--uploads-per-minute", "100000", "--max-uploads", "10000"});
  std::map<std::string, int> answers;
  for (const auto& f : files) {
    const HttpResult r = upload(server.port(), read_bytes(f), "application/octet-stream");
    const std::string what = r.status < 300 ? std::to_string(r.status) : std::to_string(r.status) + " " + code_of(r);
    ++answers[what];
    EXPECT_TRUE(r.status == 201 || r.status == 200 || r.status == 413 || r.status == 422) << f << ": " << r.body.substr(0, 300);
    EXPECT_EQ(code_of(r).find("(no code") != std::string::npos, r.status < 300) << f << ": " << r.body.substr(0, 300);
  }
  std::string summary;
  for (const auto& [what, n] : answers) summary += " " + what + " x" + std::to_string(n);
  std::printf("%zu validator assets:%s\n", files.size(), summary.c_str());
  EXPECT_EQ(http_get(server.port(), "/healthz").status, 200);
}

}  // namespace
}  // namespace embody::test
