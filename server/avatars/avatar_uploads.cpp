#include "avatars/avatar_uploads.hpp"

#include <algorithm>
#include <chrono>
#include <utility>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <vector>

#include <embody/avatar/gltf_loader.hpp>

#include "avatars/avatar_loader.hpp"
#include "avatars/avatar_registry.hpp"
#include "avatars/content_hash.hpp"
#include "app/metrics.hpp"

namespace embody::server {

namespace fs = std::filesystem;

namespace {

constexpr size_t kIdHexDigits = 24;  // 96 bits of SHA-256

std::string error_body(const std::string& code, const std::string& message, const std::string& failure) {
  nlohmann::json body = {{"code", code}, {"message", message}};
  if (!failure.empty()) body["failure"] = failure;
  // The message may quote a stranger's file (names, URIs): invalid UTF-8 is replaced.
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// What the first bytes say the file is: a GLB (a VRM when its JSON names the VRM extension), a
// .gltf (a JSON object), or neither (empty).
std::string model_extension(const std::vector<unsigned char>& bytes) {
  if (bytes.size() >= 20 && std::memcmp(bytes.data(), "glTF", 4) == 0) {
    uint32_t json_length = 0;
    std::memcpy(&json_length, bytes.data() + 12, 4);
    const size_t n = std::min<size_t>(json_length, bytes.size() - 20);
    const std::string_view json(reinterpret_cast<const char*>(bytes.data() + 20), n);
    const bool vrm = json.find("\"VRM\"") != std::string_view::npos || json.find("\"VRMC_vrm\"") != std::string_view::npos;
    return vrm ? ".vrm" : ".glb";
  }
  size_t first = 0;
  while (first < bytes.size() && std::isspace(bytes[first])) ++first;
  if (first < bytes.size() && bytes[first] == '{') return ".gltf";
  return "";
}

std::optional<std::vector<unsigned char>> read_file(const fs::path& path, size_t limit) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec || size > limit) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  std::vector<unsigned char> bytes(size);
  if (!in || (size && !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size))))
    return std::nullopt;
  return bytes;
}

// A display name from ?name=: printable, at most 64 bytes, never empty.
std::string clean_name(const std::string& wanted, const std::string& id) {
  std::string name;
  for (char c : wanted)
    if (static_cast<unsigned char>(c) >= 0x20 && c != 0x7f && name.size() < 64) name += c;
  while (!name.empty() && name.back() == ' ') name.pop_back();
  return name.empty() ? "uploaded " + id.substr(0, 8) : name;
}

// What the classifier made of it, for the uploader to read (README, "Bring your own avatar"):
// the loader's and classifier's warnings, what was looked for and not found, each found slot's
// confidence, the rest pose and how sure the facing is.
void add_report(const Avatar& a, nlohmann::json& entry) {
  std::vector<std::string> warnings = a.skeleton.warnings;
  warnings.insert(warnings.end(), a.humanoid.warnings.begin(), a.humanoid.warnings.end());
  nlohmann::json confidence = nlohmann::json::object();
  for (size_t i = 0; i < kSlotCount; ++i)
    if (a.humanoid.nodes[i] >= 0) confidence[std::string(slot_name(slot_at(i)))] = a.humanoid.evidence[i].confidence;
  entry["report"] = {{"warnings", warnings},
                     {"not_found", a.humanoid.not_found},
                     {"confidence", confidence},
                     {"pose", a.humanoid.pose},
                     {"facing_confidence", a.humanoid.sides.confidence}};
}

int64_t unix_now() {
  return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

bool upload_type_allowed(std::string_view content_type) {
  const std::string t = lower(content_type.substr(0, content_type.find(';')));
  std::string_view v = t;
  while (!v.empty() && v.back() == ' ') v.remove_suffix(1);
  return v == "model/gltf-binary" || v == "model/gltf+json" || v == "application/octet-stream" || v == "model/vrm";
}

AvatarUploads::AvatarUploads(AvatarRegistry& registry, const AvatarLoader& loader, Metrics& metrics, UploadSettings settings,
                             std::unique_ptr<SharedAvatarStore> shared)
    : registry_(registry), loader_(loader), metrics_(metrics), settings_(std::move(settings)), shared_(std::move(shared)) {
  std::error_code ec;
  fs::create_directories(settings_.dir / "incoming", ec);
  if (ec) spdlog::error("uploads: cannot create {}: {}", (settings_.dir / "incoming").string(), ec.message());
  // Bodies a stopped server was receiving are of no use to anyone.
  for (const auto& e : fs::directory_iterator(settings_.dir / "incoming", ec)) fs::remove(e.path(), ec);
  for (unsigned i = 0; i < std::max(1u, settings_.upload_threads); ++i) threads_.emplace_back([this] { run_uploads(); });
  for (unsigned i = 0; i < std::max(1u, settings_.fetch_threads); ++i) threads_.emplace_back([this] { run_fetches(); });
}

AvatarUploads::~AvatarUploads() { stop(); }

void AvatarUploads::stop() {
  std::deque<Job> left;
  std::deque<Fetch> unfetched;
  {
    std::lock_guard lock(jobs_mutex_);
    stopping_ = true;
    left.swap(jobs_);
    unfetched.swap(fetches_);
  }
  jobs_cv_.notify_all();
  fetches_cv_.notify_all();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  for (auto& job : left) {
    std::error_code ec;
    fs::remove(job.request.body_file, ec);
    job.done(refuse(503, "stopping", "the server is stopping; upload again"));
  }
  for (auto& f : unfetched)
    for (auto& done : f.waiting) done(false);
}

size_t AvatarUploads::load_kept() {
  size_t kept = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(settings_.dir, ec)) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    auto meta = nlohmann::json::parse(in, nullptr, false);
    const std::string id = e.path().stem().string();
    if (!meta.is_object() || !meta.contains("file") || !meta["file"].is_string()) {
      spdlog::warn("uploads: {} is not an upload's record; skipped", e.path().string());
      continue;
    }
    const fs::path file = settings_.dir / fs::path(meta["file"].get<std::string>()).filename();
    auto bytes = read_file(file, settings_.max_bytes);
    if (!bytes) {
      spdlog::warn("uploads: {} is missing or over max-avatar-bytes; skipped", file.string());
      continue;
    }
    BuiltAvatar built = build_upload(*bytes, file.filename().string(), file, id, meta.value("name", id),
                                     meta.value("uploaded_at", int64_t{0}));
    if (!built.avatar) {
      spdlog::warn("uploads: {} no longer loads ({}); skipped", file.string(), built.reason);
      continue;
    }
    if (registry_.add(std::move(built.avatar))) ++kept;
  }
  if (shared_ && kept) {
    std::lock_guard lock(jobs_mutex_);
    share_kept_ = true;
    fetches_cv_.notify_one();
  }
  return kept;
}

std::optional<UploadReply> AvatarUploads::admit(std::string_view content_type, std::optional<uint64_t> content_length,
                                                const AddressGroup& sender, double now) {
  if (!upload_type_allowed(content_type))
    return refuse(415, "unsupported_type",
                  "Content-Type '" + std::string(content_type) +
                      "' is not an avatar: send model/gltf-binary (.glb, .vrm), model/gltf+json (a .gltf with its "
                      "buffers embedded) or application/octet-stream");
  if (content_length && *content_length > settings_.max_bytes)
    return refuse(413, "too_large",
                  "the file is " + std::to_string(*content_length) + " bytes, over max-avatar-bytes (" +
                      std::to_string(settings_.max_bytes) + ")");
  const RateTable::Verdict rate = rates_.take(sender, now);
  if (rate == RateTable::Verdict::empty)
    return refuse(429, "too_many_uploads",
                  "at most " + std::to_string(static_cast<int>(rates_.burst())) + " uploads a minute from one address; wait a little");
  if (rate == RateTable::Verdict::table_full)
    return refuse(429, "too_many_uploads", "too many addresses are uploading at once; wait a little");
  return std::nullopt;
}

fs::path AvatarUploads::incoming_path() {
  return settings_.dir / "incoming" / ("body-" + std::to_string(incoming_counter_.fetch_add(1)) + "-" + std::to_string(unix_now()));
}

UploadReply AvatarUploads::refuse(unsigned status, const std::string& code, const std::string& message,
                                  const std::string& failure) {
  metrics_.count_upload_refused(code);
  return {status, error_body(code, message, failure)};
}

void AvatarUploads::submit(UploadRequest request, std::function<void(UploadReply)> done) {
  {
    std::lock_guard lock(jobs_mutex_);
    if (!stopping_ && jobs_.size() < settings_.queue) {
      jobs_.push_back({std::move(request), std::move(done)});
      jobs_cv_.notify_one();
      return;
    }
  }
  std::error_code ec;
  fs::remove(request.body_file, ec);
  done(refuse(503, "busy", "too many uploads are being checked; upload again in a moment"));
}

void AvatarUploads::fetch(const std::string& id, std::function<void(bool found)> done) {
  const bool upload_id = id.size() == kIdHexDigits &&
                         std::all_of(id.begin(), id.end(), [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
  if (!shared_ || !upload_id) return done(false);
  {
    std::lock_guard lock(jobs_mutex_);
    if (!stopping_) {
      for (auto& f : fetches_)
        if (f.id == id) {
          f.waiting.push_back(std::move(done));
          return;
        }
      if (fetches_.size() < settings_.fetch_queue) {
        fetches_.push_back({id, {}});
        fetches_.back().waiting.push_back(std::move(done));
        fetches_cv_.notify_one();
        return;
      }
    }
  }
  done(false);
}

void AvatarUploads::run_uploads() {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(jobs_mutex_);
      jobs_cv_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
      if (stopping_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    const auto start = std::chrono::steady_clock::now();
    UploadReply reply = process(job.request);
    std::error_code ec;
    fs::remove(job.request.body_file, ec);  // moved into place on success: nothing left to remove
    spdlog::info("upload: {} in {:.0f} ms", reply.status,
                 std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    job.done(std::move(reply));
  }
}

// A session waits on a fetch (its hello): these threads take nothing else, so no queue of
// uploads stands before it.
void AvatarUploads::run_fetches() {
  for (;;) {
    Fetch fetch;
    bool share = false;
    {
      std::unique_lock lock(jobs_mutex_);
      fetches_cv_.wait(lock, [&] { return stopping_ || !fetches_.empty() || share_kept_; });
      if (stopping_) return;
      if (!fetches_.empty()) {
        fetch = std::move(fetches_.front());
        fetches_.pop_front();
      } else {
        share = std::exchange(share_kept_, false);
      }
    }
    if (share) {
      share_kept();
      continue;
    }
    const auto start = std::chrono::steady_clock::now();
    const bool found = fetch_now(fetch.id);
    spdlog::info("avatar store: {} {} in {:.0f} ms", fetch.id, found ? "fetched" : "not to be had",
                 std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    for (auto& done : fetch.waiting) done(found);
  }
}

UploadReply AvatarUploads::process(const UploadRequest& request) {
  auto bytes = read_file(request.body_file, settings_.max_bytes);
  if (!bytes) return refuse(413, "too_large", "the file is over max-avatar-bytes (" + std::to_string(settings_.max_bytes) + ")");
  if (bytes->empty()) return refuse(422, "bad_model", "the request has no body: send the model file as the body");
  const std::string id = sha256_hex(*bytes).substr(0, kIdHexDigits);
  if (const Avatar* known = registry_.find(id)) {
    nlohmann::json entry = catalog_entry(*known);
    add_report(*known, entry);
    // Costs one round trip when the store has it (the usual case).
    if (shared_) {
      std::lock_guard lock(shared_mutex_);
      shared_->put(id, known->name, known->uploaded_at, *bytes);
    }
    return {200, entry.dump()};
  }
  UploadReply reply = accept(*bytes, id, clean_name(request.name, id), unix_now(), &request.body_file);
  if (reply.status == 201) {
    metrics_.avatars_uploaded.fetch_add(1, std::memory_order_relaxed);
    const Avatar* kept = registry_.find(id);
    std::unique_lock lock(shared_mutex_, std::defer_lock);
    if (shared_) lock.lock();
    if (shared_ && !shared_->put(id, kept->name, kept->uploaded_at, *bytes))
      spdlog::warn("upload: {} is kept on this node only (the cluster's store did not take it)", id);
  }
  return reply;
}

BuiltAvatar AvatarUploads::build_upload(const std::vector<unsigned char>& bytes, const std::string& source,
                                        const fs::path& file, const std::string& id, const std::string& name,
                                        int64_t uploaded_at) const {
  // In the worker, with no folder: an uploaded .gltf must carry its buffers inside.
  BuiltAvatar built = loader_.load_bytes(bytes, source, file, id);
  if (!built.avatar) return built;
  built.avatar->uploaded = true;
  built.avatar->name = name;
  built.avatar->license = "uploaded by a user";
  built.avatar->uploaded_at = uploaded_at;
  return built;
}

UploadReply AvatarUploads::accept(const std::vector<unsigned char>& bytes, const std::string& id, const std::string& name,
                                  int64_t uploaded_at, const fs::path* body_file) {
  const std::string extension = model_extension(bytes);
  if (extension.empty()) return refuse(422, "bad_model", "not a glTF file (neither GLB magic nor a JSON object)");
  const fs::path file = settings_.dir / (id + extension);
  BuiltAvatar built = build_upload(bytes, "the upload", file, id, name, uploaded_at);
  if (!built.avatar)
    return refuse(422, built.refusal == BuiltAvatar::Refusal::not_humanoid ? "not_humanoid" : "bad_model", built.reason,
                  built.failure);

  // Room made, file kept and listed as one step: two upload threads keeping files at once would
  // otherwise both evict for the same free place.
  std::lock_guard keeping(keep_mutex_);
  evict_to_make_room();
  std::error_code ec;
  if (body_file) {
    fs::rename(*body_file, file, ec);
  } else {
    const fs::path tmp = settings_.dir / (id + extension + "." + std::to_string(incoming_counter_.fetch_add(1)) + ".tmp");
    std::ofstream out(tmp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) ec = std::make_error_code(std::errc::io_error);
    if (!ec) fs::rename(tmp, file, ec);
    if (ec) fs::remove(tmp);
  }
  if (ec) return refuse(500, "storage", "the upload could not be kept: " + ec.message());
  const nlohmann::json meta = {{"file", file.filename().string()}, {"name", name}, {"uploaded_at", uploaded_at},
                               {"bytes", bytes.size()}};
  {
    const fs::path tmp = settings_.dir / (id + ".json." + std::to_string(incoming_counter_.fetch_add(1)) + ".tmp");
    std::ofstream(tmp) << meta.dump() << "\n";
    fs::rename(tmp, settings_.dir / (id + ".json"), ec);  // whole or not at all
  }
  nlohmann::json entry = catalog_entry(*built.avatar);
  add_report(*built.avatar, entry);
  spdlog::info("upload: avatar '{}' ({}, {} bytes, {} body slots) as {}", name, extension, bytes.size(),
               built.avatar->bone_count, id);
  if (!registry_.add(std::move(built.avatar))) return {200, catalog_entry(*registry_.find(id)).dump()};
  metrics_.avatars.store(static_cast<int64_t>(registry_.size()));
  return {201, entry.dump()};
}

// An avatar uploaded on another node: taken from the store only if its bytes hash to its id (a
// store anyone could write to must not be able to swap one avatar for another).
bool AvatarUploads::fetch_now(const std::string& id) {
  if (registry_.find(id)) return true;
  std::optional<SharedAvatar> shared;
  {
    std::lock_guard lock(shared_mutex_);
    shared = shared_->get(id);
  }
  if (!shared) return false;
  if (shared->bytes.empty() || sha256_hex(shared->bytes).substr(0, kIdHexDigits) != id) {
    spdlog::warn("avatar store: the bytes under {} do not hash to it; not taken", id);
    return false;
  }
  const UploadReply reply = accept(shared->bytes, id, clean_name(shared->name, id), shared->uploaded_at, nullptr);
  if (reply.status != 201 && reply.status != 200) {
    spdlog::warn("avatar store: {} refused here: {}", id, reply.body);
    return false;
  }
  metrics_.avatars_fetched.fetch_add(1, std::memory_order_relaxed);
  return registry_.find(id) != nullptr;
}

// The uploads this node kept, into the store where it lacks them (one round trip each when it
// has them).
void AvatarUploads::share_kept() {
  size_t shared = 0, failed = 0;
  for (const Avatar* a : registry_.list()) {
    if (!a->uploaded) continue;
    auto bytes = read_file(a->file, settings_.max_bytes);
    std::lock_guard lock(shared_mutex_);
    if (bytes && shared_->put(a->id, a->name, a->uploaded_at, *bytes)) ++shared;
    else ++failed;
  }
  spdlog::info("avatar store: {} kept uploads in the cluster's store, {} not", shared, failed);
}

// Past max-uploads, the oldest upload no one wears goes (its files too).
void AvatarUploads::evict_to_make_room() {
  for (;;) {
    std::vector<const Avatar*> uploads;
    for (const Avatar* a : registry_.list())
      if (a->uploaded) uploads.push_back(a);
    if (uploads.size() < settings_.max_uploads) return;
    std::sort(uploads.begin(), uploads.end(), [](const Avatar* a, const Avatar* b) { return a->uploaded_at < b->uploaded_at; });
    bool evicted = false;
    for (const Avatar* a : uploads) {
      const std::string id = a->id;
      const fs::path file = a->file;
      if (!registry_.retire(id)) continue;
      std::error_code ec;
      fs::remove(file, ec);
      fs::remove(settings_.dir / (id + ".json"), ec);
      spdlog::info("uploads: evicted '{}' (max-uploads {})", id, settings_.max_uploads);
      evicted = true;
      break;
    }
    if (!evicted) return;  // every upload is worn: keep them all, one over the bound
  }
}

}  // namespace embody::server
