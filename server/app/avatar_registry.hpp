// The avatars this node serves: every file under <assets>/avatars, loaded and classified once at
// start. Read-only afterwards, so sessions and rooms on any thread share it without locks.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/skeleton.hpp>
#include <embody/ik/finger_rig.hpp>

namespace embody {
class IkRig;
}

namespace embody::server {

struct Avatar {
  std::string id;                       // from the file name: [a-z0-9_-], unique
  std::string name;
  std::string license;
  std::filesystem::path file;           // the model file
  std::string url;                      // where clients download it, on this server
  std::vector<std::string> files;       // what /avatars/<id>/<file> may serve (beside `file`)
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

class AvatarRegistry {
 public:
  // Loads every .glb/.vrm/.gltf in `dir` (and <sub>/scene.gltf); refuses files over `max_bytes`
  // and non-humanoids, remembering why. Metadata overrides come from `dir`/avatars.json when present:
  // {"<id>": {"name": "...", "license": "..."}}.
  static AvatarRegistry load(const std::filesystem::path& dir, size_t max_bytes);

  const Avatar* find(const std::string& id) const;
  const std::vector<std::unique_ptr<Avatar>>& avatars() const { return avatars_; }
  const std::vector<RefusedAvatar>& refused() const { return refused_; }
  // The default avatar for a client that names none (the first in id order), or nullptr.
  const Avatar* fallback() const { return avatars_.empty() ? nullptr : avatars_.front().get(); }
  // The JSON array served at /api/avatars (built once).
  const std::string& catalog_json() const { return catalog_json_; }

 private:
  std::vector<std::unique_ptr<Avatar>> avatars_;
  std::map<std::string, const Avatar*> by_id_;
  std::vector<RefusedAvatar> refused_;
  std::string catalog_json_;
};

}  // namespace embody::server
