// embody-avatar-worker: loads and classifies one avatar file for the server, in a process of its
// own, so that a file built to crash or exhaust the parser takes down this process and nothing
// else (the server's side: avatars/avatar_worker_client).
//
//   embody-avatar-worker --memory-mb N --cpu-seconds N     reads a request on stdin
//   embody-avatar-worker --probe                           reports its sandbox and exits
//
// It shuts itself in first (worker/sandbox.hpp), then reads the request (worker/worker_format.hpp)
// to its end, answers on stdout and exits. Exit status: 0 answered (a refusal is an answer too),
// 2 the request was malformed, 3 the memory limit was reached.
#include <cerrno>
#include <optional>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <new>
#include <set>
#include <string>
#include <unistd.h>
#include <vector>

#include <embody/avatar/gltf_loader.hpp>
#include <embody/avatar/gltf_prescan.hpp>
#include <embody/ik/finger_rig.hpp>
#include <embody/ik/rig.hpp>
#include <embody/recognize/classifier.hpp>

#include "worker/sandbox.hpp"
#include "worker/worker_format.hpp"

namespace {

using namespace embody;
using namespace embody::worker;


// Exactly `size` bytes of stdin into `out` (false: it ended first).
bool read_exactly(uint8_t* out, size_t size) {
  while (size > 0) {
    const ssize_t n = read(0, out, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    out += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

// The request on stdin: its header line, then each part read straight into the buffer it will
// stay in (fresh memory costs a page fault per page: each byte of the file is touched once here).
std::optional<WorkerRequest> read_request(std::string& error) {
  std::string line;
  for (char c; line.size() < (1u << 20);) {
    if (!read_exactly(reinterpret_cast<uint8_t*>(&c), 1)) return error = "no header line", std::nullopt;
    if (c == '\n') break;
    line += c;
  }
  auto request = decode_request_header(line, error);
  if (!request) return std::nullopt;
  bool whole = read_exactly(request->bytes.data(), request->bytes.size());
  for (auto& [uri, part] : request->buffers) whole = whole && read_exactly(part.data(), part.size());
  uint8_t extra;
  if (!whole) return error = "the request is cut short", std::nullopt;
  if (read_exactly(&extra, 1)) return error = "bytes after the last buffer", std::nullopt;
  return request;
}

bool write_all(const std::string& text) {
  size_t at = 0;
  while (at < text.size()) {
    const ssize_t n = write(1, text.data() + at, text.size() - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    at += static_cast<size_t>(n);
  }
  return true;
}

LoadOptions load_options(const FileLimits& limits) {
  LoadOptions options;
  options.max_bytes = limits.max_bytes;
  options.max_nodes = limits.max_nodes;
  options.max_accessors = limits.max_accessors;
  options.max_meshes = limits.max_meshes;
  return options;
}

// The external files a .gltf names (buffers and images, not data: URIs), as the loader's
// pre-scan finds them: the JSON is the stranger's, so this runs here and not in the server. A file
// the pre-scan refuses names none; the load that follows says why.
WorkerAnswer list_uris(const WorkerRequest& request) {
  WorkerAnswer answer;
  answer.outcome = WorkerAnswer::Outcome::uris;
  try {
    const LoadOptions options = load_options(request.limits);
    const GltfOutline outline = prescan_gltf_json(split_gltf_file(request.bytes, request.name), request.name, options);
    for (const auto& f : outline.buffer_files) answer.buffers.push_back(f.uri);
    for (const auto& f : outline.image_files) answer.images.push_back(f.uri);
  } catch (const AvatarLoadError&) {
  }
  return answer;
}

WorkerAnswer load(const WorkerRequest& request) {
  WorkerAnswer answer;
  Skeleton skeleton;
  try {
    // Only what the server read and sent: the loader opens no file (and the sandbox would refuse).
    ExternalFiles externals;
    for (const auto& [uri, bytes] : request.buffers) externals.buffers[uri] = bytes;
    externals.images.insert(request.images.begin(), request.images.end());
    skeleton = load_skeleton_from_memory(request.bytes, request.name, externals, load_options(request.limits));
  } catch (const AvatarLoadError& e) {
    answer.outcome = WorkerAnswer::Outcome::bad_model;
    answer.reason = e.what();
    return answer;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {  // a library's own (length_error, out_of_range): still a refusal
    answer.outcome = WorkerAnswer::Outcome::bad_model;
    answer.reason = request.name + ": the loader failed: " + e.what();
    return answer;
  }
  HumanoidMap humanoid = classify(skeleton);
  if (!humanoid.humanoid) {
    answer.outcome = WorkerAnswer::Outcome::not_humanoid;
    answer.reason = "not a humanoid: " + humanoid.reason;
    return answer;
  }
  // The server builds these again from what it validated; building them here first means a
  // skeleton that would break them breaks this process, not the server.
  IkRig rig(skeleton, humanoid);
  if (!rig.valid()) {
    answer.outcome = WorkerAnswer::Outcome::bad_model;
    answer.reason = request.name + ": the IK rig cannot be built: " + rig.error();
    return answer;
  }
  (void)build_finger_rig(skeleton, humanoid);
  answer.outcome = WorkerAnswer::Outcome::loaded;
  answer.skeleton = std::move(skeleton);
  answer.humanoid = std::move(humanoid);
  return answer;
}

unsigned long number_flag(int argc, char** argv, const char* name) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], name) == 0) return std::strtoul(argv[i + 1], nullptr, 10);
  return 0;
}

bool has_flag(int argc, char** argv, const char* name) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], name) == 0) return true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  SandboxSettings settings;
  settings.memory_bytes = number_flag(argc, argv, "--memory-mb") << 20;
  settings.cpu_seconds = static_cast<unsigned>(number_flag(argc, argv, "--cpu-seconds"));
  const SandboxReport sandbox = enter_sandbox(settings);
  try {
    if (has_flag(argc, argv, "--probe")) {
      // Proof, not promise: the probe tries to read a file every system has.
      WorkerAnswer answer;
      answer.outcome = WorkerAnswer::Outcome::bad_model;
      answer.sandbox = sandbox;
      std::FILE* f = std::fopen("/etc/passwd", "r");
      answer.reason = f ? "the sandbox let this process open /etc/passwd" : std::string("probe: ") + std::strerror(errno);
      if (f) std::fclose(f);
      write_all(encode_answer(answer));
      _exit(0);
    }
    std::string error;
    auto request = read_request(error);
    if (!request) {
      std::fprintf(stderr, "embody-avatar-worker: bad request: %s\n", error.c_str());
      _exit(kExitBadRequest);
    }
    WorkerAnswer answer = request->op == WorkerRequest::Op::uris ? list_uris(*request) : load(*request);
    answer.sandbox = sandbox;
    write_all(encode_answer(answer));
  } catch (const std::bad_alloc&) {
    _exit(kExitMemory);
  }
  // _exit: no destructors of a model built from hostile bytes, and no leak check (LeakSanitizer
  // needs threads and ptrace, which the sandbox refuses).
  _exit(0);
}
