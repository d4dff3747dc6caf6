// Avatars users bring: POST /api/avatars (README, "Bring your own avatar"). The HTTP side checks
// what the request's header says (admit: type, declared size, the sender's rate), streams the body
// into a file under <data>/avatars/incoming with the size limit, then hands it here. A few upload
// threads of its own each have one file loaded and classified by the avatar worker
// (avatars/avatar_loader: a sandboxed process per file, with limits on the model, its memory and
// its time): a hostile file costs its sender's upload time and nobody's tick, I/O or process.
// Accepted files are kept under <data>/avatars as <id>.<glb|vrm|gltf> with <id>.json beside them
// (name, time) and listed again at the next start. The id is the content's SHA-256 (24 hex
// digits), so the same file uploaded twice is one avatar.
//
// In a cluster (a SharedAvatarStore given) each accepted upload also goes to the store, and an
// avatar a session asks for that this node does not have is fetched from it (fetch): the user
// uploaded on another node and the room directory sent them here. A fetched file is checked
// against its id and loaded by the worker like an upload. Fetches have threads of their own, so
// that a queue of uploads never holds up a hello waiting for its avatar, nor the other way round.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>

#include "avatars/shared_avatar_store.hpp"
#include "session/rate_table.hpp"

namespace embody::server {

class AvatarLoader;
class AvatarRegistry;
struct BuiltAvatar;
struct Metrics;

struct UploadSettings {
  std::filesystem::path dir;            // <data>/avatars
  size_t max_bytes = 20u << 20;         // max-avatar-bytes
  size_t max_uploads = 200;             // uploaded avatars kept (the oldest not worn go first)
  double per_minute = 6;                // uploads per minute from one address (as many at once)
  size_t queue = 8;                     // uploads waiting for an upload thread (busy past it)
  size_t fetch_queue = 16;              // distinct avatars waiting to be fetched from the cluster
  unsigned upload_threads = 2;          // uploads loaded at once (each one worker process)
  unsigned fetch_threads = 1;           // fetches from the cluster's store at once
};

// What a request gets back: a status, and a JSON body (the catalog entry, or {code, message}).
struct UploadReply {
  unsigned status = 201;
  std::string body;
};

struct UploadRequest {
  std::filesystem::path body_file;      // the body as received (moved into place or removed)
  std::string name;                     // ?name= (decoded), may be empty
};

// The media types an upload may declare: a GLB or VRM, a .gltf with its buffers embedded, or
// bytes whose first ones tell which.
bool upload_type_allowed(std::string_view content_type);

class AvatarUploads {
 public:
  // `shared`: the cluster's store (null on a single node).
  AvatarUploads(AvatarRegistry& registry, const AvatarLoader& loader, Metrics& metrics, UploadSettings settings,
                std::unique_ptr<SharedAvatarStore> shared = nullptr);
  ~AvatarUploads();  // stop()
  // Finishes the uploads in hand and refuses the queued ones (503 stopping); later submits are
  // refused at once. Before the io_context their replies are posted to goes.
  void stop();
  AvatarUploads(const AvatarUploads&) = delete;
  AvatarUploads& operator=(const AvatarUploads&) = delete;

  // At start: lists the uploads kept under dir again (each through the worker, as when it came).
  // Returns how many; logs those that fail. In a cluster a fetch thread then puts those the store
  // lacks into it (a Redis that restarted empty, a node that kept uploads from before it joined).
  size_t load_kept();

  // The checks made before any body byte is read (an I/O thread): the type (415), the declared
  // size (413), the sender's rate (429: per address group, session/rate_table.hpp). nullopt: read
  // the body.
  std::optional<UploadReply> admit(std::string_view content_type, std::optional<uint64_t> content_length,
                                   const AddressGroup& sender, double now);
  // A fresh path for a body being received (under dir/incoming).
  std::filesystem::path incoming_path();
  // Queues the received body for the upload threads; `done` is called on one of them with the
  // reply (or at once, on this thread, when the queue is full).
  void submit(UploadRequest request, std::function<void(UploadReply)> done);
  // A refusal with its code and message, counted in /metrics by code. `failure`: how the avatar
  // worker failed ("crashed", "memory", ...), added to the body when the worker did not answer.
  UploadReply refuse(unsigned status, const std::string& code, const std::string& message, const std::string& failure = "");

  // Asks the cluster's store for an avatar this node does not list; `done(true)` once the
  // registry has it, `done(false)` when it is not to be had (no store, not an upload's id, not in
  // the store, a file that fails its checks, the queue full). Runs `done` on a fetch thread, or
  // at once on this one. Asks for one id once however many sessions wait for it.
  void fetch(const std::string& id, std::function<void(bool found)> done);
  bool shares() const { return shared_ != nullptr; }

  const UploadSettings& settings() const { return settings_; }

 private:
  struct Job {
    UploadRequest request;
    std::function<void(UploadReply)> done;
  };
  struct Fetch {
    std::string id;
    std::vector<std::function<void(bool)>> waiting;
  };
  void run_uploads();
  void run_fetches();
  UploadReply process(const UploadRequest& request);
  // Loads and classifies an upload's bytes within the upload limits (`source` names it in the
  // loader's messages); the avatar comes back marked as an upload, with its name and time.
  BuiltAvatar build_upload(const std::vector<unsigned char>& bytes, const std::string& source,
                           const std::filesystem::path& file, const std::string& id, const std::string& name,
                           int64_t uploaded_at) const;
  // Classifies `bytes` (id: their hash) and keeps them: moved from `body_file` when given, else
  // written. 201 with the catalog entry and report, or the refusal.
  UploadReply accept(const std::vector<unsigned char>& bytes, const std::string& id, const std::string& name,
                     int64_t uploaded_at, const std::filesystem::path* body_file);
  bool fetch_now(const std::string& id);
  void share_kept();
  void evict_to_make_room();

  AvatarRegistry& registry_;
  const AvatarLoader& loader_;
  Metrics& metrics_;
  const UploadSettings settings_;

  std::mutex jobs_mutex_;
  // One each: a notify_one for an upload must never wake a fetch thread, which would sleep on.
  std::condition_variable jobs_cv_, fetches_cv_;
  std::deque<Job> jobs_;
  std::deque<Fetch> fetches_;
  bool share_kept_ = false;  // load_kept asks a fetch thread to put them in the store
  bool stopping_ = false;
  // One connection to the store, used by one upload or fetch thread at a time.
  std::mutex shared_mutex_;
  const std::unique_ptr<SharedAvatarStore> shared_;

  std::mutex keep_mutex_;  // accept(): evicting, keeping and listing one upload at a time
  // Uploads a minute per address group; after settings_, which it is made from.
  RateTable rates_{settings_.per_minute / 60.0, settings_.per_minute < 1.0 ? 1.0 : settings_.per_minute};
  std::atomic<uint64_t> incoming_counter_{0};
  std::vector<std::thread> threads_;  // last: they start once the rest is built
};

}  // namespace embody::server
