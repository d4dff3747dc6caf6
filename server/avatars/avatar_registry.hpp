// The avatars this node serves: every file under <assets>/avatars, loaded and classified once at
// start, and the avatars users upload (avatars/avatar_uploads), added while it runs. An Avatar, once
// listed, is never freed or changed: sessions and rooms on any thread keep plain pointers to it.
// The list and the catalog JSON change under a lock that only lookups at join time and the
// catalog route take (never the tick).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <shared_mutex>
#include <string>
#include <vector>

#include <embody/avatar/gltf_loader.hpp>
#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/skeleton.hpp>
#include <embody/ik/finger_rig.hpp>

namespace embody {
class IkRig;
}

namespace embody::server {

struct Avatar {
  std::string id;                       // [a-z0-9_-], unique: from the file name, or an upload's content hash
  std::string name;
  std::string license;
  std::filesystem::path file;           // the model file
  std::string url;                      // where clients download it, on this server
  std::vector<std::string> files;       // what /avatars/<id>/<file> may serve (beside `file`)
  bool uploaded = false;                // from POST /api/avatars (kept under --data)
  bool is_default = false;              // what a client that names no avatar wears
  bool mannequin = false;               // a test rig (avatars.json): offered to people last
  int64_t uploaded_at = 0;              // seconds since 1970, for uploads
  mutable std::atomic<int> wearers{0};  // sessions wearing it now (an upload no one wears may be evicted)
  Skeleton skeleton;
  HumanoidMap humanoid;
  std::shared_ptr<const IkRig> rig;     // built once; shared by every user of this avatar
  FingerRig fingers;                    // the catalog's `fingers`: how clients pose the hands
  size_t bone_count = 0;                // body slots present: bones per snapshot entry
};

struct RefusedAvatar {
  std::filesystem::path file;
  std::string reason;
};

// Loading one model file into an Avatar: the loader's error, or a classifier that found no
// humanoid, says why it was refused.
struct BuiltAvatar {
  std::unique_ptr<Avatar> avatar;       // null when refused
  enum class Refusal { none, bad_model, not_humanoid } refusal = Refusal::none;
  std::string reason;                   // when refused
  // When the avatar worker did not answer (avatars/avatar_worker_client): "crashed", "memory",
  // "cpu_time", "wall_time", "bad_answer" or "unavailable"; empty when it did.
  std::string failure;
};

// The avatar for a skeleton and its humanoid map, both already checked: its URL, the files served
// beside it (`external`: a .gltf's buffers and images, relative to its folder), the IK rig and the
// finger rig.
BuiltAvatar build_avatar(Skeleton skeleton, HumanoidMap humanoid, const std::filesystem::path& file, const std::string& id,
                         std::vector<std::string> external);
// Loads and classifies in this process: for files this machine's owner put there and trusts
// (tests, benchmarks, tools). The server loads every file through its avatar worker instead
// (avatars/avatar_loader.hpp).
BuiltAvatar build_avatar(const std::filesystem::path& file, const std::string& id, const LoadOptions& options);

// One avatar's entry in /api/avatars (also the body of an upload's 201).
nlohmann::json catalog_entry(const Avatar& a);

// Makes the avatar of one file under the avatars folder (id: from its name).
using AvatarBuilder = std::function<BuiltAvatar(const std::filesystem::path& file, const std::string& id)>;

class AvatarRegistry {
 public:
  // Loads every .glb/.vrm/.gltf in `dir` (and <sub>/scene.gltf); refuses files over `max_bytes`
  // and non-humanoids, remembering why. Metadata overrides come from `dir`/avatars.json when present:
  // {"<id>": {"name": "...", "license": "...", "default": true, "mannequin": true}}; the one marked default (else
  // the first in id order) is what a client that names no avatar wears.
  // `build` makes each avatar; up to `parallel` files at once (it must be thread-safe then).
  static std::unique_ptr<AvatarRegistry> load(const std::filesystem::path& dir, const AvatarBuilder& build,
                                              unsigned parallel = 1);
  // The same, each file loaded in this process (trusted files only: tests, benchmarks).
  static std::unique_ptr<AvatarRegistry> load(const std::filesystem::path& dir, size_t max_bytes);

  const Avatar* find(const std::string& id) const;
  // Lists `a` (its id must be new: false, and nothing changes, when it is not).
  bool add(std::unique_ptr<Avatar> a);
  // Unlists an uploaded avatar that no one wears (false when it is not one). The Avatar itself
  // stays in memory for a grace period (a session that found it a moment ago may still be about
  // to wear it); the next retire frees those that no one has worn for that long.
  bool retire(const std::string& id);
  // Unlisted avatars still in memory.
  size_t retired() const;
  void set_retired_grace(std::chrono::steady_clock::duration grace) { retired_grace_ = grace; }
  size_t size() const;
  // Every listed avatar, in id order (a copy of the pointers: they stay valid).
  std::vector<const Avatar*> list() const;
  const std::vector<RefusedAvatar>& refused() const { return refused_; }
  // The default avatar for a client that names none (avatars.json's "default", else the first
  // bundled one in id order), or nullptr. Its catalog entry says "default": true.
  const Avatar* fallback() const;
  // The JSON array served at /api/avatars (rebuilt when an avatar is added).
  std::shared_ptr<const std::string> catalog_json() const;

 private:
  void rebuild_catalog();  // with mutex_ held

  mutable std::shared_mutex mutex_;
  std::vector<std::unique_ptr<Avatar>> avatars_;  // id order
  struct Retired {
    std::unique_ptr<Avatar> avatar;
    std::chrono::steady_clock::time_point since;
  };
  std::vector<Retired> retired_;
  std::chrono::steady_clock::duration retired_grace_ = std::chrono::seconds(60);
  std::map<std::string, const Avatar*> by_id_;
  Avatar* fallback_ = nullptr;
  std::vector<RefusedAvatar> refused_;            // at load; not changed afterwards
  std::shared_ptr<const std::string> catalog_json_;
};

}  // namespace embody::server
