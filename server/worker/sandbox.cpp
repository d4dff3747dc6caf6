#include "worker/sandbox.hpp"

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace embody::worker {

namespace {

// ASan and TSan reserve terabytes of address space for their shadow memory at start, so an
// address-space limit would stop them; there the server's client watches the worker's resident
// memory instead (avatars/avatar_worker_client.cpp).
using worker::kSanitized;

void add_note(SandboxReport& report, const std::string& note) {
  if (!report.note.empty()) report.note += "; ";
  report.note += note;
}

bool set_limit(int resource, rlim_t soft, rlim_t hard) {
  const rlimit limit{soft, hard};
  return setrlimit(resource, &limit) == 0;
}

bool close_other_descriptors() {
#ifdef SYS_close_range
  if (syscall(SYS_close_range, 3u, ~0u, 0u) == 0) return true;
#endif
  // Older kernels: every descriptor number up to the limit.
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return false;
  for (rlim_t fd = 3; fd < limit.rlim_cur && fd < 65536; ++fd) close(static_cast<int>(fd));
  return true;
}

// A folder of our own, entered and removed: the working folder then has no entries and can get
// none (the kernel refuses to create files in a removed folder).
bool enter_removed_folder() {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/embody-worker-XXXXXX";
  std::vector<char> path(pattern.begin(), pattern.end());
  path.push_back('\0');
  if (!mkdtemp(path.data())) return false;
  const bool entered = chdir(path.data()) == 0;
  rmdir(path.data());
  return entered;
}

// Landlock (Linux 5.13+): a ruleset that handles every file system right this kernel knows and
// grants none, so no path can be opened, created, listed or executed any more.
bool restrict_file_system(SandboxReport& report) {
#if defined(SYS_landlock_create_ruleset) && defined(SYS_landlock_restrict_self)
  constexpr uint32_t kVersion = 1u << 0;  // LANDLOCK_CREATE_RULESET_VERSION
  const long abi = syscall(SYS_landlock_create_ruleset, nullptr, 0, kVersion);
  if (abi < 1) {
    add_note(report, std::string("landlock: ") + (errno == EOPNOTSUPP ? "disabled in this kernel" : std::strerror(errno)));
    return false;
  }
  // The file system rights of each ABI: 13 in v1, REFER in v2, TRUNCATE in v3, IOCTL_DEV in v5.
  uint64_t handled = (1ull << 13) - 1;
  if (abi >= 2) handled |= 1ull << 13;
  if (abi >= 3) handled |= 1ull << 14;
  if (abi >= 5) handled |= 1ull << 15;
  struct {
    uint64_t handled_access_fs;
  } attr{handled};
  const long ruleset = syscall(SYS_landlock_create_ruleset, &attr, sizeof attr, 0);
  if (ruleset < 0) {
    add_note(report, std::string("landlock: ") + std::strerror(errno));
    return false;
  }
  const bool ok = syscall(SYS_landlock_restrict_self, static_cast<int>(ruleset), 0) == 0;
  if (!ok) add_note(report, std::string("landlock: ") + std::strerror(errno));
  close(static_cast<int>(ruleset));
  return ok;
#else
  add_note(report, "landlock: not known to this build");
  return false;
#endif
}

#if defined(__x86_64__)
constexpr uint32_t kAuditArch = AUDIT_ARCH_X86_64;
#elif defined(__aarch64__)
constexpr uint32_t kAuditArch = AUDIT_ARCH_AARCH64;
#else
constexpr uint32_t kAuditArch = 0;
#endif

// The system calls a worker makes after this point: I/O on the descriptors it has, memory,
// signals (abort, the sanitizers' reports), time, and leaving. Everything else gets EPERM, not a
// kill: a call we did not foresee (a sanitizer's, glibc's) fails like a missing permission, and
// the worker refuses the file or dies in the open, as with any other error.
std::vector<long> allowed_calls() {
  std::vector<long> calls = {
      SYS_read, SYS_write, SYS_readv, SYS_writev, SYS_close, SYS_fstat, SYS_lseek,
      SYS_mmap, SYS_munmap, SYS_mremap, SYS_mprotect, SYS_madvise, SYS_brk,
      SYS_rt_sigaction, SYS_rt_sigprocmask, SYS_rt_sigreturn, SYS_sigaltstack,
      SYS_futex, SYS_exit, SYS_exit_group, SYS_getpid, SYS_gettid, SYS_tgkill,
      SYS_clock_gettime, SYS_clock_nanosleep, SYS_nanosleep, SYS_gettimeofday, SYS_getrandom,
      SYS_sched_yield, SYS_sched_getaffinity, SYS_prlimit64, SYS_getrlimit, SYS_set_robust_list,
  };
#ifdef SYS_newfstatat
  calls.push_back(SYS_newfstatat);
#endif
  // The sanitizers read /proc/self (maps, exe) for a report, and UBSan tests whether memory is
  // readable by writing it into a pipe of its own before it checks a vtable; refused, they report
  // errors that are not there. A sanitizer build's worker may open files and pipes (the loader's
  // own callbacks still give it none); the release build's may not.
  if (kSanitized) {
#ifdef SYS_open
    calls.push_back(SYS_open);
#endif
#ifdef SYS_pipe
    calls.push_back(SYS_pipe);
#endif
    calls.push_back(SYS_pipe2);
#ifdef SYS_readlink
    calls.push_back(SYS_readlink);
#endif
    for (long nr : {SYS_openat, SYS_readlinkat, SYS_getdents64}) calls.push_back(nr);
  }
#ifdef SYS_rseq
  calls.push_back(SYS_rseq);
#endif
#ifdef SYS_pread64
  calls.push_back(SYS_pread64);
#endif
  return calls;
}

bool install_seccomp(SandboxReport& report) {
  if (kAuditArch == 0) {
    add_note(report, "seccomp: no filter for this architecture");
    return false;
  }
  const std::vector<long> calls = allowed_calls();
  std::vector<sock_filter> program;
  auto stmt = [&](uint16_t code, uint32_t k) { program.push_back(BPF_STMT(code, k)); };
  auto jump = [&](uint16_t code, uint32_t k, uint8_t jt, uint8_t jf) { program.push_back(BPF_JUMP(code, k, jt, jf)); };
  // Another architecture's numbers mean other calls: refuse them all.
  stmt(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, arch));
  jump(BPF_JMP | BPF_JEQ | BPF_K, kAuditArch, 1, 0);
  stmt(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS);
  stmt(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, nr));
#if defined(__x86_64__)
  // x32 calls (bit 30) are the same calls by other numbers.
  jump(BPF_JMP | BPF_JGE | BPF_K, 0x40000000u, 0, 1);
  stmt(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | EPERM);
#endif
  for (long nr : calls) {
    jump(BPF_JMP | BPF_JEQ | BPF_K, static_cast<uint32_t>(nr), 0, 1);
    stmt(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);
  }
  stmt(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | EPERM);
  sock_fprog prog{static_cast<unsigned short>(program.size()), program.data()};
  if (prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, &prog) != 0) {
    add_note(report, std::string("seccomp: ") + std::strerror(errno));
    return false;
  }
  return true;
}

}  // namespace

SandboxReport enter_sandbox(const SandboxSettings& settings) {
  SandboxReport report;
  report.no_files = close_other_descriptors() && enter_removed_folder();
  if (!report.no_files) add_note(report, std::string("working folder: ") + std::strerror(errno));
  set_limit(RLIMIT_CORE, 0, 0);
  set_limit(RLIMIT_NOFILE, 16, 16);
  if (settings.cpu_seconds)
    report.cpu_limit = set_limit(RLIMIT_CPU, settings.cpu_seconds, settings.cpu_seconds + 1);
  if (settings.memory_bytes && !kSanitized)
    report.memory_limit = set_limit(RLIMIT_AS, settings.memory_bytes, settings.memory_bytes);
  if (kSanitized) add_note(report, "memory: watched by the server (a sanitizer build cannot limit its address space)");
  if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) {
    add_note(report, std::string("no_new_privs: ") + std::strerror(errno));
    return report;  // neither Landlock nor seccomp take without it
  }
  if (kSanitized) add_note(report, "sanitizer build: file opens allowed for the sanitizers' reports (no Landlock)");
  else report.landlock = restrict_file_system(report);
  report.seccomp = install_seccomp(report);
  return report;
}

}  // namespace embody::worker
