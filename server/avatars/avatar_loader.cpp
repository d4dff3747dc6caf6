#include "avatars/avatar_loader.hpp"

#include <fstream>
#include <optional>

#include "app/metrics.hpp"

namespace embody::server {

namespace fs = std::filesystem;

namespace {

std::optional<std::vector<uint8_t>> read_bytes(const fs::path& path, size_t limit, std::string& error) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) return error = "cannot read: " + ec.message(), std::nullopt;
  if (size > limit) return error = "file is " + std::to_string(size) + " bytes, over the limit of " + std::to_string(limit), std::nullopt;
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> bytes(size);
  if (!in || (size && !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size))))
    return error = "cannot read", std::nullopt;
  return bytes;
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// `path` lies inside `folder` (both made absolute, links resolved as far as they exist).
bool inside(const fs::path& folder, const fs::path& path) {
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(folder, ec);
  if (ec) return false;
  const fs::path target = fs::weakly_canonical(path, ec);
  if (ec) return false;
  auto b = base.begin(), t = target.begin();
  for (; b != base.end(); ++b, ++t)
    if (t == target.end() || *b != *t) return false;
  return t != target.end();
}

BuiltAvatar refused(BuiltAvatar::Refusal refusal, std::string reason, std::string failure = "") {
  BuiltAvatar built;
  built.refusal = refusal;
  built.reason = std::move(reason);
  built.failure = std::move(failure);
  return built;
}

}  // namespace

std::string safe_relative_uri(const std::string& uri) {
  std::string path;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && hex_digit(uri[i + 1]) >= 0 && hex_digit(uri[i + 2]) >= 0) {
      path += static_cast<char>(hex_digit(uri[i + 1]) * 16 + hex_digit(uri[i + 2]));
      i += 2;
    } else {
      path += uri[i];
    }
  }
  if (path.empty() || path.size() > 1024 || path.front() == '/' || path.find('\\') != std::string::npos ||
      path.find('\0') != std::string::npos || path.find(':') != std::string::npos)
    return "";
  for (const auto& part : fs::path(path))
    if (part == "..") return "";
  return path;
}

BuiltAvatar AvatarLoader::load_file(const fs::path& file, const std::string& id) const {
  std::string error;
  auto bytes = read_bytes(file, limits_.max_bytes, error);
  if (!bytes) return refused(BuiltAvatar::Refusal::bad_model, file.string() + ": " + error);
  worker::WorkerRequest request;
  request.name = file.string();
  request.limits = limits_;
  std::vector<std::string> external;
  if (file.extension() == ".gltf") {
    // Which files it names: the worker reads the JSON, the server only the names it gets back.
    worker::WorkerRequest ask = request;
    ask.op = worker::WorkerRequest::Op::uris;
    ask.bytes = *bytes;
    const WorkerRun listed = worker_.run(ask);
    if (listed.status != WorkerRun::Status::answered)
      return refused(BuiltAvatar::Refusal::bad_model, file.string() + ": " + refusal_message(listed, worker_.settings()),
                     status_name(listed.status));
    size_t budget = limits_.max_bytes - bytes->size();
    const fs::path folder = file.parent_path();
    auto allowed = [&](const std::string& uri) -> std::optional<fs::path> {
      const std::string path = safe_relative_uri(uri);
      std::error_code ec;
      if (path.empty() || !inside(folder, folder / path) || !fs::is_regular_file(folder / path, ec)) return std::nullopt;
      return folder / path;
    };
    for (const auto& uri : listed.answer->buffers) {
      auto path = allowed(uri);
      if (!path) continue;  // the load then says the buffer is missing
      auto buffer = read_bytes(*path, budget, error);
      if (!buffer)
        return refused(BuiltAvatar::Refusal::bad_model, file.string() + ": buffer '" + uri + "': " + error +
                                                            " (the file and its buffers share max-avatar-bytes)");
      budget -= buffer->size();
      request.buffers.emplace_back(uri, std::move(*buffer));
      external.push_back(uri);
    }
    for (const auto& uri : listed.answer->images)
      if (allowed(uri)) {
        request.images.push_back(uri);
        external.push_back(uri);
      }
  }
  request.bytes = std::move(*bytes);
  return build(request, file, id, std::move(external));
}

BuiltAvatar AvatarLoader::load_bytes(const std::vector<uint8_t>& bytes, const std::string& source, const fs::path& file,
                                     const std::string& id) const {
  worker::WorkerRequest request;
  request.name = source;
  request.bytes = bytes;
  request.limits = limits_;
  return build(request, file, id, {});
}

BuiltAvatar AvatarLoader::build(const worker::WorkerRequest& request, const fs::path& file, const std::string& id,
                                std::vector<std::string> external) const {
  WorkerRun run = worker_.run(request);
  metrics_.count_avatar_worker_run(run.status == WorkerRun::Status::answered ? [&] {
    switch (run.answer->outcome) {
      case worker::WorkerAnswer::Outcome::loaded: return "loaded";
      case worker::WorkerAnswer::Outcome::not_humanoid: return "not_humanoid";
      default: return "bad_model";
    }
  }() : status_name(run.status), run.seconds, run.peak_resident_bytes);
  if (run.status != WorkerRun::Status::answered)
    return refused(BuiltAvatar::Refusal::bad_model, request.name + ": " + refusal_message(run, worker_.settings()),
                   status_name(run.status));
  worker::WorkerAnswer& answer = *run.answer;
  if (answer.outcome == worker::WorkerAnswer::Outcome::not_humanoid)
    return refused(BuiltAvatar::Refusal::not_humanoid, answer.reason);
  if (answer.outcome != worker::WorkerAnswer::Outcome::loaded) return refused(BuiltAvatar::Refusal::bad_model, answer.reason);
  return build_avatar(std::move(answer.skeleton), std::move(answer.humanoid), file, id, std::move(external));
}

}  // namespace embody::server
