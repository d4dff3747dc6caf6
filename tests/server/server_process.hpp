// Starts a real embody-server on an ephemeral port for a test and stops it with SIGTERM.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "test_paths.hpp"

extern char** environ;

namespace embody::test {

// Thrown when the server exits before it listens (a refused configuration): its exit status and
// everything it wrote.
struct ServerExited : std::runtime_error {
  ServerExited(int status, std::string log)
      : std::runtime_error("embody-server exited at start (status " + std::to_string(status) + "); log: " + log),
        status(status), log(std::move(log)) {}
  int status;
  std::string log;
};

// The words of EMBODY_SERVER_WRAPPER (split on white space), or none: a command the server is
// started under, e.g. "valgrind -q --error-exitcode=0" for a memory check of every server test.
inline std::vector<std::string> wrapper_from_environment() {
  std::vector<std::string> words;
  if (const char* env = std::getenv("EMBODY_SERVER_WRAPPER")) {
    std::istringstream in(env);
    for (std::string w; in >> w;) words.push_back(w);
  }
  return words;
}

class ServerProcess {
 public:
  // `args` are extra flags (e.g. {"--tick-rate", "30"}). `wrapper` is a command the server is
  // started under for this test alone (e.g. {"prlimit", "--nofile=64:64", "--"}); it comes before
  // EMBODY_SERVER_WRAPPER's words, so that a limit it sets covers the environment's wrapper too.
  // A wrapper must exec the server in its own process (prlimit, valgrind do): pid() is the process
  // started, and it is that process the test watches and signals. Waits until the server
  // listens; throws ServerExited if it stops first.
  explicit ServerProcess(std::vector<std::string> args = {}, std::vector<std::string> wrapper = {}) {
    static int counter = 0;
    dir_ = std::filesystem::temp_directory_path() /
           ("embody_server_" + std::to_string(getpid()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(dir_);
    const auto port_file = dir_ / "port";
    log_ = dir_ / "server.log";
    std::vector<std::string> argv = wrapper;
    for (auto& w : wrapper_from_environment()) argv.push_back(w);
    const std::vector<std::string> server_argv = {(binary_dir() / "bin" / "embody-server").string(),
                                     "--host", "127.0.0.1", "--port", "0",
                                     "--port-file", port_file.string(),
                                     "--assets", (source_dir() / "assets").string(),
                                     "--threads", "2", "--log-level", "debug"};
    argv.insert(argv.end(), server_argv.begin(), server_argv.end());
    // What the server keeps (uploads) goes to this test's folder unless the test names one.
    if (std::find(args.begin(), args.end(), "--data") == args.end()) args.insert(args.end(), {"--data", (dir_ / "data").string()});
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargv;
    for (auto& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    // Both appending: stderr (the server's log, a sanitizer's or valgrind's report) and stdout
    // write at the end of the one file; with stderr at its own offset, whatever went to stdout
    // would be written over.
    posix_spawn_file_actions_addopen(&actions, 2, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND, 0644);
    posix_spawn_file_actions_addopen(&actions, 1, log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    // posix_spawnp: a wrapper is found on PATH; the server's own path is absolute.
    if (posix_spawnp(&pid_, cargv[0], &actions, nullptr, cargv.data(), environ) != 0)
      throw std::runtime_error("cannot start " + argv[0]);
    posix_spawn_file_actions_destroy(&actions);
    // Under a wrapper such as valgrind the server starts many times slower.
    wrapped_ = argv.size() > server_argv.size() + args.size();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(wrapped_ ? 120 : 20);
    while (std::chrono::steady_clock::now() < deadline) {
      std::ifstream in(port_file);
      if (in >> port_ && port_ > 0) return;
      int status;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        ServerExited exited(WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), log());
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);  // no destructor runs for a constructor that throws
        throw exited;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    throw std::runtime_error("embody-server did not start listening; log: " + log());
  }

  // Stops the server with SIGTERM, so that a sanitizer build's exit checks (LeakSanitizer) run as
  // well, and fails the test on any sanitizer report in its log: a report from the server process
  // would otherwise go unseen when the test itself passes.
  ~ServerProcess() {
    if (pid_ > 0 && terminate(wrapped_ ? std::chrono::seconds(30) : std::chrono::seconds(5)) == -1) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
    if (auto report = sanitizer_report(log()); !report.empty())
      ADD_FAILURE() << "embody-server's sanitizer report:\n" << report;
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  // The sanitizer reports in `log` (ASan, LSan, TSan, UBSan, and valgrind's memory errors when
  // the server ran under EMBODY_SERVER_WRAPPER=valgrind), or "". Boost's and the standard
  // library's frames make a report tens of KB long: kept are the report's own lines and the
  // frames in the project's code, up to 80 lines.
  static std::string sanitizer_report(const std::string& log) {
    size_t at = std::string::npos;
    for (const char* mark : {"ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "WARNING: ThreadSanitizer",
                             "ThreadSanitizer: reported", "runtime error:",
                             // valgrind (memcheck): "==PID== Invalid read of size 8", and a
                             // system call handed freed memory ("points to unaddressable byte(s)")
                             "Invalid read of size", "Invalid write of size", "Invalid free",
                             "points to unaddressable byte"})
      at = std::min(at, log.find(mark));
    if (at == std::string::npos) return {};
    const size_t from = log.rfind('\n', at);
    std::istringstream in(log.substr(from == std::string::npos ? 0 : from + 1));
    std::string out, line;
    for (int kept = 0; kept < 80 && std::getline(in, line);) {
      // A sanitizer's frame ("    #3 0x... in f") or valgrind's ("==12==    at 0x...: f", "by 0x...").
      const bool frame = line.find("    #") == 0 || line.find("==    at 0x") != std::string::npos ||
                         line.find("==    by 0x") != std::string::npos;
      if (frame && line.find("embody::") == std::string::npos) continue;
      out += line.substr(0, 300) + "\n";
      ++kept;
    }
    return out;
  }

  uint16_t port() const { return port_; }
  // The process started (the wrapper's, which execs the server in place), -1 once it has exited
  // and been reaped.
  pid_t pid() const { return pid_; }

  // Whether the process still runs. Once it has exited it is reaped here: exit_status() says how
  // (128 + the signal for a crash, e.g. 139 for SIGSEGV).
  bool running() {
    if (pid_ <= 0) return false;
    int status;
    if (waitpid(pid_, &status, WNOHANG) != pid_) return true;
    exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    pid_ = -1;
    return false;
  }
  int exit_status() const { return exit_status_; }

  // Sends SIGTERM and returns the exit status (or -1 if it had to be killed after `timeout`).
  int terminate(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    if (pid_ <= 0) return exit_status_;  // already gone (never kill(-1, ...))
    kill(pid_, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return exit_status_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

  // kill -9: no goodbye, no lease release (a crashed node).
  void kill_hard() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

  std::string log() const {
    std::ifstream in(log_);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

 private:
  std::filesystem::path dir_, log_;
  pid_t pid_ = -1;
  int exit_status_ = -1;
  bool wrapped_ = false;  // started under a wrapper: slower to start and to stop
  uint16_t port_ = 0;
};

}  // namespace embody::test
