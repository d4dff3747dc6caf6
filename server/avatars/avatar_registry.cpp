#include "avatars/avatar_registry.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <set>
#include <thread>
#include <mutex>
#include <nlohmann/json.hpp>

#include <embody/avatar/avatar_files.hpp>
#include <embody/recognize/classifier.hpp>
#include <embody/avatar/gltf_loader.hpp>
#include <embody/ik/solver.hpp>

namespace embody::server {

namespace fs = std::filesystem;

namespace {

std::string make_id(const fs::path& file) {
  std::string stem = (file.filename() == "scene.gltf" || file.filename() == "scene.glb")
                         ? file.parent_path().filename().string()
                         : file.stem().string();
  std::string id;
  for (char c : stem) {
    unsigned char u = static_cast<unsigned char>(c);
    if (std::isalnum(u)) id += static_cast<char>(std::tolower(u));
    else if (c == '-' || c == '_') id += c;
    else id += '_';
  }
  return id.empty() ? "avatar" : id;
}

nlohmann::json vec_json(const vec3& v) { return {v.x, v.y, v.z}; }

// A trusted .gltf's external buffers and images (relative URIs, as the file writes them), for
// the in-process build; the server has the worker list them (avatars/avatar_loader.cpp).
std::vector<std::string> external_files(const fs::path& file) {
  std::vector<std::string> files;
  if (file.extension() != ".gltf") return files;
  std::ifstream in(file);
  auto doc = nlohmann::json::parse(in, nullptr, false);
  if (!doc.is_object()) return files;
  for (const char* list : {"buffers", "images"}) {
    auto it = doc.find(list);
    if (it == doc.end() || !it->is_array()) continue;
    for (const auto& item : *it) {
      if (!item.is_object() || !item.contains("uri") || !item["uri"].is_string()) continue;
      const std::string uri = item["uri"];
      if (uri.rfind("data:", 0) != 0 && uri.find("://") == std::string::npos) files.push_back(uri);
    }
  }
  return files;
}

// The catalog's `fingers` (README, "The avatar catalog"): per side, the fingers the avatar has in
// wire order, each joint's node, axes in its parent's rest frame and angles in radians.
nlohmann::json fingers_json(const FingerRig& rig) {
  static constexpr const char* kNames[kFingerCount] = {"thumb", "index", "middle", "ring", "little"};
  nlohmann::json out = nlohmann::json::object();
  for (int side = 0; side < 2; ++side) {
    nlohmann::json fingers = nlohmann::json::array();
    for (const FingerChain& c : rig.sides[side]) {
      nlohmann::json joints = nlohmann::json::array();
      for (const FingerJoint& j : c.joints) {
        nlohmann::json joint = {{"node", j.node}, {"curl_axis", vec_json(j.curl_axis)}, {"open", j.open}, {"max_curl", j.max_curl}};
        if (j.max_spread > 0.0f) joint["spread_axis"] = vec_json(j.spread_axis), joint["max_spread"] = j.max_spread;
        joints.push_back(joint);
      }
      fingers.push_back({{"finger", kNames[c.finger]}, {"joints", joints}});
    }
    out[side == 0 ? "left" : "right"] = fingers;
  }
  return out;
}

}  // namespace

BuiltAvatar build_avatar(const fs::path& file, const std::string& id, const LoadOptions& options) {
  BuiltAvatar built;
  Skeleton skeleton;
  try {
    skeleton = load_skeleton(file.string(), options);
  } catch (const AvatarLoadError& e) {
    built.refusal = BuiltAvatar::Refusal::bad_model;
    built.reason = e.what();
    return built;
  }
  HumanoidMap humanoid = classify(skeleton);
  if (!humanoid.humanoid) {
    built.refusal = BuiltAvatar::Refusal::not_humanoid;
    built.reason = "not a humanoid: " + humanoid.reason;
    return built;
  }
  return build_avatar(std::move(skeleton), std::move(humanoid), file, id, external_files(file));
}

BuiltAvatar build_avatar(Skeleton skeleton, HumanoidMap humanoid, const fs::path& file, const std::string& id,
                         std::vector<std::string> external) {
  BuiltAvatar built;
  auto avatar = std::make_unique<Avatar>();
  avatar->file = file;
  avatar->id = id;
  avatar->skeleton = std::move(skeleton);
  avatar->humanoid = std::move(humanoid);
  const bool in_folder = file.filename() == "scene.gltf" || file.filename() == "scene.glb";
  const bool served_by_name = in_folder || file.extension() == ".gltf";
  avatar->url = "/avatars/" + avatar->id + (served_by_name ? "/" + file.filename().string() : "");
  if (served_by_name) avatar->files.push_back(file.filename().string());
  if (file.extension() == ".gltf") avatar->files.insert(avatar->files.end(), external.begin(), external.end());
  avatar->name = avatar->id;
  avatar->license = "see the avatar's source";
  avatar->bone_count = avatar->humanoid.body_slots().size();
  avatar->rig = std::make_shared<IkRig>(avatar->skeleton, avatar->humanoid);
  avatar->fingers = build_finger_rig(avatar->skeleton, avatar->humanoid);
  built.avatar = std::move(avatar);
  return built;
}

nlohmann::json catalog_entry(const Avatar& a) {
  nlohmann::json bones = nlohmann::json::object();
  for (size_t i = 0; i < kSlotCount; ++i) {
    int n = a.humanoid.nodes[i];
    if (n >= 0) bones[std::string(slot_name(slot_at(i)))] = {{"name", a.skeleton.nodes[n].name}, {"node", n}};
  }
  nlohmann::json order = nlohmann::json::array();
  for (Slot s : a.humanoid.body_slots()) order.push_back(std::string(slot_name(s)));
  nlohmann::json entry = {{"id", a.id},
                          {"name", a.name},
                          {"url", a.url},
                          {"license", a.license},
                          {"bones", bones},
                          {"bone_order", order},
                          {"forward", vec_json(a.humanoid.forward)},
                          {"up", vec_json(a.humanoid.up)},
                          {"fingers", fingers_json(a.fingers)},
                          {"height", a.skeleton.height}};
  if (a.uploaded) entry["uploaded"] = true;
  if (a.is_default) entry["default"] = true;
  if (a.mannequin) entry["mannequin"] = true;
  return entry;
}

std::unique_ptr<AvatarRegistry> AvatarRegistry::load(const fs::path& dir, size_t max_bytes) {
  LoadOptions options;
  options.max_bytes = max_bytes;
  return load(dir, [options](const fs::path& file, const std::string& id) { return build_avatar(file, id, options); });
}

std::unique_ptr<AvatarRegistry> AvatarRegistry::load(const fs::path& dir, const AvatarBuilder& build, unsigned parallel) {
  auto reg = std::make_unique<AvatarRegistry>();
  nlohmann::json meta = nlohmann::json::object();
  if (std::ifstream in(dir / "avatars.json"); in) {
    meta = nlohmann::json::parse(in, nullptr, false);
    if (!meta.is_object()) {
      reg->refused_.push_back({dir / "avatars.json", "not a JSON object; metadata ignored"});
      meta = nlohmann::json::object();
    }
  }
  std::vector<std::pair<fs::path, std::string>> files;  // file, id
  std::set<std::string> ids;
  for (const auto& file : avatar_files(dir)) {
    std::string id = make_id(file);
    while (ids.count(id)) id += "_";
    ids.insert(id);
    files.emplace_back(file, id);
  }
  // Each file is built by whichever of `parallel` threads takes it next; the results keep the
  // files' order, so what the registry lists does not depend on who was faster.
  std::vector<BuiltAvatar> built(files.size());
  std::atomic<size_t> next{0};
  auto take = [&] {
    for (size_t i; (i = next.fetch_add(1)) < files.size();) built[i] = build(files[i].first, files[i].second);
  };
  std::vector<std::thread> threads;
  for (unsigned t = 1; t < std::max(1u, parallel) && t < files.size(); ++t) threads.emplace_back(take);
  take();
  for (auto& t : threads) t.join();
  for (size_t i = 0; i < files.size(); ++i) {
    if (!built[i].avatar) {
      reg->refused_.push_back({files[i].first, built[i].reason});
      continue;
    }
    Avatar& a = *built[i].avatar;
    if (auto m = meta.find(a.id); m != meta.end() && m->is_object()) {
      a.name = m->value("name", a.name);
      a.license = m->value("license", a.license);
      a.mannequin = m->value("mannequin", false);
      a.is_default = m->value("default", false) && !reg->fallback_;
      if (a.is_default) reg->fallback_ = &a;
    }
    reg->by_id_[a.id] = &a;
    reg->avatars_.push_back(std::move(built[i].avatar));
  }
  std::sort(reg->avatars_.begin(), reg->avatars_.end(), [](const auto& a, const auto& b) { return a->id < b->id; });
  if (!reg->fallback_ && !reg->avatars_.empty()) reg->fallback_ = reg->avatars_.front().get();
  if (reg->fallback_) reg->fallback_->is_default = true;
  reg->rebuild_catalog();
  return reg;
}

void AvatarRegistry::rebuild_catalog() {
  nlohmann::json catalog = nlohmann::json::array();
  for (const auto& a : avatars_) catalog.push_back(catalog_entry(*a));
  catalog_json_ = std::make_shared<const std::string>(catalog.dump());
}

const Avatar* AvatarRegistry::find(const std::string& id) const {
  std::shared_lock lock(mutex_);
  auto it = by_id_.find(id);
  return it == by_id_.end() ? nullptr : it->second;
}

bool AvatarRegistry::add(std::unique_ptr<Avatar> a) {
  std::unique_lock lock(mutex_);
  if (!a || by_id_.count(a->id)) return false;
  by_id_[a->id] = a.get();
  auto at = std::lower_bound(avatars_.begin(), avatars_.end(), a->id, [](const auto& x, const std::string& id) { return x->id < id; });
  avatars_.insert(at, std::move(a));
  if (!fallback_) {
    fallback_ = avatars_.front().get();
    fallback_->is_default = true;
  }
  rebuild_catalog();
  return true;
}

bool AvatarRegistry::retire(const std::string& id) {
  std::unique_lock lock(mutex_);
  auto it = std::find_if(avatars_.begin(), avatars_.end(), [&](const auto& a) { return a->id == id; });
  if (it == avatars_.end() || !(*it)->uploaded || (*it)->wearers.load() > 0 || it->get() == fallback_) return false;
  by_id_.erase(id);
  const auto now = std::chrono::steady_clock::now();
  retired_.push_back({std::move(*it), now});
  avatars_.erase(it);
  // Freed once no one has worn one for a grace period: whoever found it (a hello, a download)
  // had a moment to start wearing it, and a wearer is counted before it re-checks the registry
  // (ClientSession::wear), so after that no one holds it. Evictions no longer pile up for ever.
  std::erase_if(retired_, [&](const Retired& r) {
    return r.avatar->wearers.load() == 0 && now - r.since > retired_grace_;
  });
  rebuild_catalog();
  return true;
}

size_t AvatarRegistry::retired() const {
  std::shared_lock lock(mutex_);
  return retired_.size();
}

size_t AvatarRegistry::size() const {
  std::shared_lock lock(mutex_);
  return avatars_.size();
}

std::vector<const Avatar*> AvatarRegistry::list() const {
  std::shared_lock lock(mutex_);
  std::vector<const Avatar*> out;
  for (const auto& a : avatars_) out.push_back(a.get());
  return out;
}

const Avatar* AvatarRegistry::fallback() const {
  std::shared_lock lock(mutex_);
  return fallback_;
}

std::shared_ptr<const std::string> AvatarRegistry::catalog_json() const {
  std::shared_lock lock(mutex_);
  return catalog_json_;
}

}  // namespace embody::server
