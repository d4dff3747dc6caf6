#include "avatars/avatar_worker_client.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace embody::server {

namespace {

using Clock = std::chrono::steady_clock;

using worker::kExitBadRequest;
using worker::kExitMemory;
using worker::kSanitized;

// The worker's environment: the sanitizers' settings and TMPDIR, nothing else. The server's own
// environment may hold secrets (EMBODY_AUTH_SECRET), and a worker a file has taken over could
// write them into its answer, which goes back to whoever sent the file.
std::vector<std::string> worker_environment() {
  std::vector<std::string> env;
  for (char** e = environ; e && *e; ++e) {
    const std::string_view v(*e);
    for (std::string_view keep : {"ASAN_OPTIONS=", "UBSAN_OPTIONS=", "TSAN_OPTIONS=", "LSAN_OPTIONS=", "TMPDIR="})
      if (v.substr(0, keep.size()) == keep) env.emplace_back(v);
  }
  return env;
}

std::vector<char*> pointers(std::vector<std::string>& words) {
  std::vector<char*> out;
  for (auto& w : words) out.push_back(w.data());
  out.push_back(nullptr);
  return out;
}

size_t resident_bytes(pid_t pid) {
  std::ifstream statm("/proc/" + std::to_string(pid) + "/statm");
  size_t pages = 0, resident = 0;
  if (!(statm >> pages >> resident)) return 0;
  return resident * static_cast<size_t>(sysconf(_SC_PAGESIZE));
}

// SIGPIPE, should the worker die while it is being written to, must not end the server: blocked
// in this thread for the run, and any that came discarded before the mask is restored.
class SigpipeBlock {
 public:
  SigpipeBlock() {
    sigemptyset(&pipe_);
    sigaddset(&pipe_, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_, &old_);
  }
  ~SigpipeBlock() {
    const timespec zero{0, 0};
    while (sigtimedwait(&pipe_, nullptr, &zero) > 0) {
    }
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }

 private:
  sigset_t pipe_, old_;
};

class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() { reset(); }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  void reset() {
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

}  // namespace

std::filesystem::path default_worker_program() {
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "embody-avatar-worker";
  return self.parent_path() / "embody-avatar-worker";
}

const char* status_name(WorkerRun::Status status) {
  switch (status) {
    case WorkerRun::Status::answered: return "answered";
    case WorkerRun::Status::crashed: return "crashed";
    case WorkerRun::Status::memory: return "memory";
    case WorkerRun::Status::cpu_time: return "cpu_time";
    case WorkerRun::Status::wall_time: return "wall_time";
    case WorkerRun::Status::bad_answer: return "bad_answer";
    case WorkerRun::Status::unavailable: return "unavailable";
  }
  return "crashed";
}

std::string refusal_message(const WorkerRun& run, const WorkerSettings& settings) {
  switch (run.status) {
    case WorkerRun::Status::answered: return "";
    case WorkerRun::Status::crashed: return "the file crashed the avatar loader (" + run.detail + ")";
    case WorkerRun::Status::memory:
      return "the file exceeded the avatar loader's memory limit (" + std::to_string(settings.memory_bytes >> 20) + " MB)";
    case WorkerRun::Status::cpu_time:
      return "the file exceeded the avatar loader's CPU-time limit (" + std::to_string(settings.cpu_seconds) + " s)";
    case WorkerRun::Status::wall_time:
      return "the file exceeded the avatar loader's time limit (" + std::to_string(static_cast<int>(run.seconds + 0.5)) + " s)";
    case WorkerRun::Status::bad_answer: return "the avatar loader's answer was refused (" + run.detail + ")";
    case WorkerRun::Status::unavailable: return "the avatar loader could not be started (" + run.detail + ")";
  }
  return "the avatar loader failed";
}

AvatarWorkerClient::AvatarWorkerClient(WorkerSettings settings) : settings_(std::move(settings)) {
  if (settings_.program.empty()) settings_.program = default_worker_program();
  if (settings_.wall_seconds <= 0) settings_.wall_seconds = 2.0 * settings_.cpu_seconds + 1.0;
}

WorkerRun AvatarWorkerClient::run(const worker::WorkerRequest& request) const {
  WorkerRun run = run_program({}, worker::encode_request(request), request.limits.max_nodes);
  if (run.status == WorkerRun::Status::answered && run.answer && request.op == worker::WorkerRequest::Op::load &&
      run.answer->outcome == worker::WorkerAnswer::Outcome::uris) {
    run.status = WorkerRun::Status::bad_answer;
    run.detail = "a list of files where a load was asked for";
    run.answer.reset();
  }
  return run;
}

WorkerRun AvatarWorkerClient::probe() const { return run_program({"--probe"}, {}, 0); }

WorkerRun AvatarWorkerClient::run_program(const std::vector<std::string>& extra_args, const std::vector<uint8_t>& input,
                                          size_t max_nodes) const {
  WorkerRun run;
  const auto start = Clock::now();
  const auto deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(settings_.wall_seconds));
  SigpipeBlock no_sigpipe;

  int in_pipe[2], out_pipe[2];
  if (pipe2(in_pipe, O_CLOEXEC) != 0) return run.detail = std::strerror(errno), run;
  Fd in_read(in_pipe[0]), in_write(in_pipe[1]);
  if (pipe2(out_pipe, O_CLOEXEC) != 0) return run.detail = std::strerror(errno), run;
  Fd out_read(out_pipe[0]), out_write(out_pipe[1]);

  std::vector<std::string> args = {settings_.program.string(), "--memory-mb", std::to_string(settings_.memory_bytes >> 20),
                                   "--cpu-seconds", std::to_string(settings_.cpu_seconds)};
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  std::vector<std::string> env = worker_environment();
  auto argv = pointers(args), envp = pointers(env);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, in_read.get(), 0);
  posix_spawn_file_actions_adddup2(&actions, out_write.get(), 1);
  // No descriptor of the server's (client sockets, files) reaches the worker.
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, defaults;
  sigemptyset(&none);
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGPIPE);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  // A group of its own: a kill reaches whatever it may have started too.
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETPGROUP);
  pid_t pid = -1;
  const int spawned = posix_spawn(&pid, args[0].c_str(), &actions, &attr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  in_read.reset();
  out_write.reset();
  if (spawned != 0) {
    run.detail = args[0] + ": " + std::strerror(spawned);
    return run;
  }
  // The worker sets these on itself too; from here they hold even if it never gets that far.
  const rlimit cpu{settings_.cpu_seconds, settings_.cpu_seconds + 1};
  prlimit(pid, RLIMIT_CPU, &cpu, nullptr);
  if (!kSanitized) {
    const rlimit as{settings_.memory_bytes, settings_.memory_bytes};
    prlimit(pid, RLIMIT_AS, &as, nullptr);
  }
  fcntl(in_write.get(), F_SETFL, O_NONBLOCK);
  fcntl(out_read.get(), F_SETFL, O_NONBLOCK);

  enum class Killed { no, memory, wall, answer } killed = Killed::no;
  std::string answer;
  size_t written = 0;
  if (input.empty()) in_write.reset();
  // A sanitizer build's worker keeps shadow memory and a quarantine of freed blocks: the same
  // file takes about three times the memory there.
  const size_t resident_limit = kSanitized ? settings_.memory_bytes * 4 : settings_.memory_bytes;
  for (;;) {
    run.peak_resident_bytes = std::max(run.peak_resident_bytes, resident_bytes(pid));
    if (run.peak_resident_bytes > resident_limit) killed = Killed::memory;
    else if (Clock::now() >= deadline) killed = Killed::wall;
    if (killed != Killed::no) break;
    pollfd fds[2] = {{out_read.get(), POLLIN, 0}, {in_write.get(), POLLOUT, 0}};
    const nfds_t count = in_write.get() >= 0 ? 2 : 1;
    poll(fds, count, 20);  // 20 ms: how often the resident memory and the deadline are looked at
    if (count == 2 && (fds[1].revents & (POLLOUT | POLLERR | POLLHUP))) {
      const ssize_t n = write(in_write.get(), input.data() + written, input.size() - written);
      if (n > 0) written += static_cast<size_t>(n);
      if ((n < 0 && errno != EAGAIN && errno != EINTR) || written == input.size()) in_write.reset();
    }
    if (fds[0].revents & (POLLIN | POLLERR | POLLHUP)) {
      char chunk[1 << 16];
      const ssize_t n = read(out_read.get(), chunk, sizeof chunk);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) break;  // the worker closed its stdout
      if (n > 0) answer.append(chunk, static_cast<size_t>(n));
      if (answer.size() > settings_.max_answer_bytes) {
        killed = Killed::answer;
        break;
      }
    }
  }
  if (killed != Killed::no) kill(-pid, SIGKILL);
  // Its stdout closed, it should be gone at once; one that lingers is killed at the deadline.
  int status = 0;
  rusage usage{};
  // Whatever it started goes with it (a worker proper starts nothing: its sandbox refuses fork).
  const auto reap_group = [pid] { kill(-pid, SIGKILL); };
  for (;;) {
    const pid_t done = wait4(pid, &status, WNOHANG, &usage);
    if (done == pid || (done < 0 && errno != EINTR)) break;
    if (Clock::now() >= deadline && killed == Killed::no) {
      killed = Killed::wall;
      kill(-pid, SIGKILL);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  reap_group();
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const double cpu_seconds = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                             (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) / 1e6;

  if (killed == Killed::memory) return run.status = WorkerRun::Status::memory, run;
  if (killed == Killed::wall) return run.status = WorkerRun::Status::wall_time, run;
  if (killed == Killed::answer) {
    run.status = WorkerRun::Status::bad_answer;
    run.detail = "over " + std::to_string(settings_.max_answer_bytes) + " bytes";
    return run;
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    // SIGXCPU at the soft CPU limit, SIGKILL at the hard one a second later.
    if (sig == SIGXCPU || (sig == SIGKILL && cpu_seconds + 0.05 >= settings_.cpu_seconds)) {
      run.status = WorkerRun::Status::cpu_time;
      return run;
    }
    run.status = WorkerRun::Status::crashed;
    const char* name = strsignal(sig);
    run.detail = "signal " + std::to_string(sig) + (name ? std::string(", ") + name : "");
    return run;
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == kExitMemory) return run.status = WorkerRun::Status::memory, run;
  if (code != 0) {
    run.status = WorkerRun::Status::crashed;
    run.detail = code == kExitBadRequest ? "it refused the request" : "exit status " + std::to_string(code);
    return run;
  }
  worker::AnswerLimits limits;
  limits.max_bytes = settings_.max_answer_bytes;
  limits.max_nodes = max_nodes;
  std::string error;
  run.answer = worker::decode_answer(answer, limits, error);
  if (!run.answer) {
    run.status = WorkerRun::Status::bad_answer;
    run.detail = error;
    return run;
  }
  run.status = WorkerRun::Status::answered;
  return run;
}

}  // namespace embody::server
