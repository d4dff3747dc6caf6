// What the server and its avatar worker (embody-avatar-worker) say to each other over the
// worker's stdin and stdout. Each side decodes what the other sends as untrusted: the server
// because the worker has just parsed a stranger's file and may be that file's puppet, the worker
// because it trusts nothing it did not check.
//
// Request (server -> worker's stdin): one line of JSON, the header, then the file's bytes and
// each external buffer's bytes in the header's order:
//   {"op": "load" | "uris", "name": "...", "bytes": N, "buffers": [{"uri": "...", "bytes": N}],
//    "images": ["..."], "limits": {"max_bytes": N, "max_nodes": N, "max_accessors": N, "max_meshes": N}}\n
// "uris" asks only which external files a .gltf names (the server then reads those it may, from
// the file's own folder, and asks again with "load"): the server parses no avatar JSON itself.
//
// Answer (worker's stdout -> server): one JSON object,
//   {"outcome": "loaded" | "bad_model" | "not_humanoid" | "uris", "reason": "...",
//    "skeleton": {...}, "humanoid": {...}, "buffers": [...], "images": [...], "sandbox": {...}}
// and nothing after it. A worker that dies, overruns a limit or writes anything else is refused
// by the server's client (avatars/avatar_worker_client), never believed.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody::worker {

// How the worker exits when it has no answer to write (0: it answered, a refusal included).
inline constexpr int kExitBadRequest = 2;  // the request was malformed
inline constexpr int kExitMemory = 3;      // an allocation failed at the memory limit

// A sanitizer build (ASan, TSan): its shadow memory needs terabytes of address space and its
// reports need /proc, so both sides of the worker relax what they must (worker/sandbox.cpp,
// avatars/avatar_worker_client.cpp).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif
#else
inline constexpr bool kSanitized = false;
#endif


// The loader's bounds for one file (embody::LoadOptions' fields the server sets).
struct FileLimits {
  size_t max_bytes = 20u << 20;
  size_t max_nodes = 5000, max_accessors = 20000, max_meshes = 2000;
};

struct WorkerRequest {
  enum class Op { load, uris } op = Op::load;
  std::string name;                 // how messages name the file ("the upload", "knight.gltf")
  std::vector<uint8_t> bytes;       // the file
  std::vector<std::pair<std::string, std::vector<uint8_t>>> buffers;  // external buffers, by uri
  std::vector<std::string> images;  // image uris that exist beside the file (never sent: not decoded)
  FileLimits limits;
};

std::vector<uint8_t> encode_request(const WorkerRequest& request);
// nullopt with `error` set when the bytes are not a request this version writes.
std::optional<WorkerRequest> decode_request(std::span<const uint8_t> bytes, std::string& error);

// A request's header line (without its newline): the request with its parts sized but not yet
// filled (bytes and each buffer's bytes resized to what follows), so that a reader can read each
// part straight into its place. Fresh memory is dear (every page a fault): the worker touches
// each byte of the file once.
std::optional<WorkerRequest> decode_request_header(std::string_view line, std::string& error);

// What the worker managed to shut itself into (worker/sandbox.hpp), reported with each answer.
struct SandboxReport {
  bool memory_limit = false;   // RLIMIT_AS (not under ASan/TSan, whose shadow memory needs terabytes)
  bool cpu_limit = false;      // RLIMIT_CPU
  bool no_files = false;       // an empty working folder, no descriptors but stdin/stdout/stderr
  bool landlock = false;       // no file system access at all (Linux 5.13+ with Landlock enabled)
  bool seccomp = false;        // system calls beyond reading, writing and memory refused
  std::string note;            // why one of them is missing
};

struct WorkerAnswer {
  enum class Outcome { loaded, bad_model, not_humanoid, uris } outcome = Outcome::bad_model;
  std::string reason;                 // bad_model, not_humanoid: what the loader or classifier said
  Skeleton skeleton;                  // loaded
  HumanoidMap humanoid;               // loaded
  std::vector<std::string> buffers;   // uris: the external buffers the file names
  std::vector<std::string> images;    // uris: the external images the file names
  SandboxReport sandbox;
};

std::string encode_answer(const WorkerAnswer& answer);

// Bounds the server holds an answer to, beyond its own consistency.
struct AnswerLimits {
  size_t max_bytes = 64u << 20;      // the answer's text
  size_t max_nodes = 5000;
  size_t max_string_bytes = 4096;    // one name, warning or reason
  size_t max_strings = 20000;        // warnings, evidence lines, uris, in all
};

// Checks everything the server will rely on: every node, child, root, joint and slot index in
// range, parents and children agreeing, no cycle, every number finite, a humanoid's required
// slots present, strings and counts within `limits`. World transforms and depths are recomputed
// here from the local ones, never taken from the worker. nullopt with `error` naming the first
// problem.
std::optional<WorkerAnswer> decode_answer(std::string_view text, const AnswerLimits& limits, std::string& error);

}  // namespace embody::worker
