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

class ServerProcess {
 public:
  // `args` are extra flags (e.g. {"--tick-rate", "30"}). Waits until the server listens; throws
  // ServerExited if it stops first.
  explicit ServerProcess(std::vector<std::string> args = {}) {
    static int counter = 0;
    dir_ = std::filesystem::temp_directory_path() /
           ("embody_server_" + std::to_string(getpid()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(dir_);
    const auto port_file = dir_ / "port";
    log_ = dir_ / "server.log";
    std::vector<std::string> argv = {(binary_dir() / "bin" / "embody-server").string(),
                                     "--host", "127.0.0.1", "--port", "0",
                                     "--port-file", port_file.string(),
                                     "--assets", (source_dir() / "assets").string(),
                                     "--threads", "2", "--log-level", "debug"};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargv;
    for (auto& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 2, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 1, log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (posix_spawn(&pid_, cargv[0], &actions, nullptr, cargv.data(), environ) != 0)
      throw std::runtime_error("cannot start " + argv[0]);
    posix_spawn_file_actions_destroy(&actions);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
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
    if (pid_ > 0 && terminate(std::chrono::seconds(5)) == -1) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
    if (auto report = sanitizer_report(log()); !report.empty())
      ADD_FAILURE() << "embody-server's sanitizer report:\n" << report;
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  // The sanitizer reports in `log` (ASan, LSan, TSan, UBSan), or "". Boost's and the standard
  // library's frames make a report tens of KB long: kept are the report's own lines and the
  // frames in the project's code, up to 80 lines.
  static std::string sanitizer_report(const std::string& log) {
    size_t at = std::string::npos;
    for (const char* mark : {"ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "WARNING: ThreadSanitizer",
                             "ThreadSanitizer: reported", "runtime error:"})
      at = std::min(at, log.find(mark));
    if (at == std::string::npos) return {};
    const size_t from = log.rfind('\n', at);
    std::istringstream in(log.substr(from == std::string::npos ? 0 : from + 1));
    std::string out, line;
    for (int kept = 0; kept < 80 && std::getline(in, line);) {
      const bool frame = line.find("    #") == 0;
      if (frame && line.find("embody::") == std::string::npos) continue;
      out += line.substr(0, 300) + "\n";
      ++kept;
    }
    return out;
  }

  uint16_t port() const { return port_; }
  pid_t pid() const { return pid_; }

  // Sends SIGTERM and returns the exit status (or -1 if it had to be killed after `timeout`).
  int terminate(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    kill(pid_, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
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
  uint16_t port_ = 0;
};

}  // namespace embody::test
