// Every avatar file the server takes, loaded and classified by the avatar worker (a process of its
// own, avatars/avatar_worker_client): the bundled files at start, uploads, and files fetched from
// the cluster's store. The server never parses a model; it reads the files a bundled .gltf names
// beside itself by the rules below, and builds the Avatar from the worker's checked answer.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "avatars/avatar_registry.hpp"
#include "avatars/avatar_worker_client.hpp"

namespace embody::server {

struct Metrics;

class AvatarLoader {
 public:
  AvatarLoader(const AvatarWorkerClient& worker, Metrics& metrics, worker::FileLimits limits)
      : worker_(worker), metrics_(metrics), limits_(limits) {}

  // A file under the avatars folder. A .gltf's external buffers are read from its own folder:
  // relative URIs only, no "..", nothing a link leads outside to, within max_bytes with the file.
  BuiltAvatar load_file(const std::filesystem::path& file, const std::string& id) const;
  // A stranger's bytes (an upload, the cluster's store): no file is read beside them. `source`
  // names the file in messages ("the upload"); `file` is where it will be kept.
  BuiltAvatar load_bytes(const std::vector<uint8_t>& bytes, const std::string& source, const std::filesystem::path& file,
                         const std::string& id) const;

  const worker::FileLimits& limits() const { return limits_; }

 private:
  // Runs the worker and turns what happened into a BuiltAvatar (counted in /metrics).
  BuiltAvatar build(const worker::WorkerRequest& request, const std::filesystem::path& file, const std::string& id,
                    std::vector<std::string> external) const;

  const AvatarWorkerClient& worker_;
  Metrics& metrics_;
  const worker::FileLimits limits_;
};

// Whether `uri` (as a .gltf writes it, percent-decoded as the loader decodes it) may name a file
// beside it: relative, no "..", no scheme, no backslash, no NUL; the decoded path or "" when not.
std::string safe_relative_uri(const std::string& uri);

}  // namespace embody::server
