#include <embody/avatar/gltf_loader.hpp>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string_view>
#include <unordered_set>

#include <embody/avatar/gltf_prescan.hpp>
#include <embody/avatar/vrm_bone_map.hpp>

namespace embody {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw AvatarLoadError(file + ": " + what);
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

// Names longer than this are cut (at a UTF-8 boundary): real rigs name bones in a few dozen
// bytes, and a name goes into the catalog, the report and error messages that others receive.
constexpr size_t kMaxNameBytes = 128;

std::string shortened_name(const std::string& name) {
  if (name.size() <= kMaxNameBytes) return name;
  size_t cut = kMaxNameBytes;
  while (cut > 0 && (static_cast<unsigned char>(name[cut]) & 0xC0) == 0x80) --cut;  // not inside a character
  return name.substr(0, cut);
}

// tinygltf quotes what it could not read (a data: URI whole, say): a message that goes back to
// whoever sent the file must not carry megabytes of it. Any run of over 120 characters without
// a space keeps its first 60 and says how long it was.
std::string clip_long_runs(const std::string& text) {
  constexpr size_t kLongest = 120, kKept = 60;
  std::string out;
  size_t at = 0;
  while (at < text.size()) {
    size_t end = text.find_first_of(" \n\t", at);
    if (end == std::string::npos) end = text.size();
    if (end - at > kLongest)
      out.append(text, at, kKept).append("...(" + std::to_string(end - at) + " characters)");
    else
      out.append(text, at, end - at);
    if (end < text.size()) out.push_back(text[end]);
    at = end + 1;
  }
  return out;
}

// The server never decodes images: accept every image as it is, decoded or not.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                const unsigned char*, int, void*) {
  return true;
}

// a + b and a * b in size_t, false when they wrap.
bool add_size(size_t a, size_t b, size_t& out) { return !__builtin_add_overflow(a, b, &out); }
bool mul_size(size_t a, size_t b, size_t& out) { return !__builtin_mul_overflow(a, b, &out); }

// a + b (+ c) printed exactly, even where it does not fit in 64 bits.
std::string exact_sum(size_t a, size_t b, size_t c = 0) {
  unsigned __int128 v = static_cast<unsigned __int128>(a) + b + c;
  std::string out;
  do {
    out.insert(out.begin(), static_cast<char>('0' + static_cast<int>(v % 10)));
    v /= 10;
  } while (v);
  return out;
}

// The accessor elements one file may have read after parsing, and what is still left.
class WorkBudget {
 public:
  // What one visit of a primitive through a node costs, in elements: a few map lookups and eight
  // corners cost about what four elements of two accessors do.
  static constexpr size_t kVisit = 4;

  WorkBudget(const std::string& file, size_t limit) : file_(file), limit_(limit) {}

  // Takes `n` elements; throws when the file has asked for more than the limit.
  void spend(size_t n) {
    if (!limit_) return;
    if (n > limit_ - used_)
      fail(file_, "the skins and meshes ask for more than " + std::to_string(limit_) +
                      " accessor elements to be read, the limit");
    used_ += n;
  }

 private:
  const std::string& file_;
  size_t limit_, used_ = 0;
};

// A checked window onto one accessor's elements. `data == nullptr`: nothing to read, either all
// zeros (no bufferView) or compressed (Draco, or a view on a data-less meshopt fallback buffer).
struct AccessorView {
  const uint8_t* data = nullptr;
  size_t count = 0;
  size_t stride = 0;
  int component_type = 0;
  int components = 0;
  bool normalized = false;

  float component(size_t element, int c) const {
    if (!data) return 0.0f;
    const uint8_t* p = data + element * stride;
    switch (component_type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float v;
        std::memcpy(&v, p + 4 * c, 4);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
        float v = p[c];
        return normalized ? v / 255.0f : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        uint16_t v;
        std::memcpy(&v, p + 2 * c, 2);
        return normalized ? v / 65535.0f : static_cast<float>(v);
      }
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        float v = static_cast<int8_t>(p[c]);
        return normalized ? std::max(v / 127.0f, -1.0f) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        int16_t v;
        std::memcpy(&v, p + 2 * c, 2);
        return normalized ? std::max(v / 32767.0f, -1.0f) : static_cast<float>(v);
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        uint32_t v;
        std::memcpy(&v, p + 4 * c, 4);
        return static_cast<float>(v);
      }
    }
    return 0.0f;
  }
};

class ModelReader {
 public:
  // `dataless`: buffers that hold no data (meshopt fallbacks) -> the byteLength they declare.
  ModelReader(const tinygltf::Model& model, const std::string& file,
              const std::map<int, size_t>& dataless)
      : model_(model), file_(file), dataless_(dataless), checked_(model.accessors.size()) {}

  // Validates accessors[index] against its bufferView and buffer; throws naming the exact place
  // (`used_by` says who named it). Each accessor is checked once; later calls return the view.
  // Every sum and product is checked for wrapping: a file may say anything up to 2^64.
  AccessorView view(int index, const std::string& used_by) const {
    if (index >= 0 && index < static_cast<int>(checked_.size()) && checked_[index])
      return *checked_[index];
    AccessorView v = check(index, used_by);
    checked_[index] = v;
    return v;
  }

  // The same, naming the user only when the accessor is not known good yet.
  template <class Name>
  AccessorView view_named(int index, const Name& used_by) const {
    if (index >= 0 && index < static_cast<int>(checked_.size()) && checked_[index])
      return *checked_[index];
    return view(index, used_by());
  }

 private:
  AccessorView check(int index, const std::string& used_by) const {
    const std::string where = "accessors[" + std::to_string(index) + "]";
    if (index < 0 || index >= static_cast<int>(model_.accessors.size()))
      fail(file_, used_by + " names " + where + ", which does not exist (" +
                      std::to_string(model_.accessors.size()) + " accessors)");
    const auto& acc = model_.accessors[index];
    AccessorView v;
    v.count = acc.count;
    v.component_type = acc.componentType;
    v.normalized = acc.normalized;
    v.components = tinygltf::GetNumComponentsInType(acc.type);
    int component_size = tinygltf::GetComponentSizeInBytes(acc.componentType);
    if (v.components <= 0 || component_size <= 0) fail(file_, where + " has an unknown type");
    const size_t element_size = static_cast<size_t>(v.components) * component_size;
    if (acc.bufferView < 0) return v;  // all zeros per the spec (or a Draco-compressed stream)
    const std::string bv_where = "bufferViews[" + std::to_string(acc.bufferView) + "]";
    if (acc.bufferView >= static_cast<int>(model_.bufferViews.size()))
      fail(file_, where + " names " + bv_where + ", which does not exist");
    const auto& bv = model_.bufferViews[acc.bufferView];
    if (bv.buffer < 0 || bv.buffer >= static_cast<int>(model_.buffers.size()))
      fail(file_, bv_where + " names buffers[" + std::to_string(bv.buffer) + "], which does not exist");
    const auto& buffer = model_.buffers[bv.buffer];
    const auto dataless = dataless_.find(bv.buffer);
    const size_t buffer_size = dataless != dataless_.end() ? dataless->second : buffer.data.size();
    size_t view_end = 0;
    if (!add_size(bv.byteOffset, bv.byteLength, view_end) || view_end > buffer_size)
      fail(file_, bv_where + " runs past the end of buffers[" + std::to_string(bv.buffer) +
                      "] (needs " + exact_sum(bv.byteOffset, bv.byteLength) + " bytes, has " +
                      std::to_string(buffer_size) + ")");
    v.stride = bv.byteStride ? bv.byteStride : element_size;
    if (v.stride < element_size) fail(file_, bv_where + " has a byteStride smaller than its elements");
    // byteOffset + stride * (count - 1) + element_size, each step checked.
    size_t needed = 0;
    bool fits = true;
    if (acc.count > 0) {
      size_t span = 0;
      fits = mul_size(v.stride, acc.count - 1, span) && add_size(span, element_size, needed) &&
             add_size(needed, acc.byteOffset, needed);
    }
    if (!fits || needed > bv.byteLength)
      fail(file_, where + " runs past the end of " + bv_where + " (needs " +
                      (fits ? std::to_string(needed) : "more than 2^64") + " bytes, has " +
                      std::to_string(bv.byteLength) + ")");
    if (dataless == dataless_.end()) v.data = buffer.data.data() + bv.byteOffset + acc.byteOffset;
    return v;
  }

  const tinygltf::Model& model_;
  const std::string& file_;
  const std::map<int, size_t>& dataless_;
  mutable std::vector<std::optional<AccessorView>> checked_;
};

void check_finite(const std::vector<double>& values, const std::string& file, const std::string& where) {
  for (size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]) || std::fabs(values[i]) > std::numeric_limits<float>::max())
      fail(file, where + "[" + std::to_string(i) + "] is not finite");
}

void read_nodes(const tinygltf::Model& model, const std::string& file, Skeleton& sk) {
  const int n = static_cast<int>(model.nodes.size());
  sk.nodes.resize(n);
  int long_names = 0;
  for (int i = 0; i < n; ++i) {
    const auto& src = model.nodes[i];
    auto& node = sk.nodes[i];
    const std::string where = "nodes[" + std::to_string(i) + "]";
    node.name = shortened_name(src.name);
    long_names += node.name.size() != src.name.size();
    node.mesh = src.mesh;
    node.skin = src.skin;
    check_finite(src.translation, file, where + ".translation");
    check_finite(src.rotation, file, where + ".rotation");
    check_finite(src.scale, file, where + ".scale");
    check_finite(src.matrix, file, where + ".matrix");
    if (src.matrix.size() == 16) {
      mat4 m;
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) m[c][r] = static_cast<float>(src.matrix[c * 4 + r]);
      node.rest_local = m;
      node.rest = decompose(m);
      node.from_matrix = true;
    } else {
      if (!src.matrix.empty()) fail(file, where + ".matrix has " + std::to_string(src.matrix.size()) + " values, not 16");
      if (src.translation.size() == 3)
        node.rest.translation = vec3(src.translation[0], src.translation[1], src.translation[2]);
      if (src.rotation.size() == 4) {
        quat q = quat_xyzw(src.rotation[0], src.rotation[1], src.rotation[2], src.rotation[3]);
        float len = glm::length(q);
        if (len < 1e-6f) fail(file, where + ".rotation is a zero quaternion");
        node.rest.rotation = q / len;
      }
      if (src.scale.size() == 3) node.rest.scale = vec3(src.scale[0], src.scale[1], src.scale[2]);
      node.rest_local = node.rest.matrix();
    }
    for (int c : src.children) {
      if (c < 0 || c >= n) fail(file, where + ".children names nodes[" + std::to_string(c) + "], which does not exist");
      if (c == i) fail(file, "cycle in the node tree: " + where + " is its own child");
      // A child listed twice would be walked twice below it, and so on down: K entries per
      // level make K^depth visits of every walk of the tree.
      if (sk.nodes[c].parent == i)
        fail(file, where + ".children names nodes[" + std::to_string(c) + "] twice");
      if (sk.nodes[c].parent >= 0)
        fail(file, "nodes[" + std::to_string(c) + "] has two parents (nodes[" +
                       std::to_string(sk.nodes[c].parent) + "] and nodes[" + std::to_string(i) + "])");
      sk.nodes[c].parent = i;
      node.children.push_back(c);
    }
  }
  if (long_names)
    sk.warnings.push_back(std::to_string(long_names) + " node names over " + std::to_string(kMaxNameBytes) +
                          " bytes were cut to that length");
  // Single parents only, so a cycle is a loop of parent links. Walk up from each node until a
  // node already known to reach a root (or to be on this walk: the cycle): every node is walked
  // once, so a 20,000-node chain costs 20,000 steps, not 20,000^2 / 2.
  {
    enum : uint8_t { kUnknown, kOnWalk, kReachesRoot };
    std::vector<uint8_t> state(n, kUnknown);
    std::vector<int> walk;
    for (int i = 0; i < n; ++i) {
      walk.clear();
      int p = i;
      while (p >= 0 && state[p] == kUnknown) {
        state[p] = kOnWalk;
        walk.push_back(p);
        p = sk.nodes[p].parent;
      }
      if (p >= 0 && state[p] == kOnWalk)
        fail(file, "cycle in the node tree through nodes[" + std::to_string(i) + "]");
      for (int w : walk) state[w] = kReachesRoot;
    }
  }
  const int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
  if (scene < static_cast<int>(model.scenes.size())) {
    std::vector<bool> listed(n, false);
    size_t repeated = 0;
    for (int r : model.scenes[scene].nodes) {
      if (r < 0 || r >= n) fail(file, "scenes[" + std::to_string(scene) + "] names nodes[" + std::to_string(r) + "], which does not exist");
      if (listed[r]) {
        ++repeated;
        continue;
      }
      listed[r] = true;
      sk.roots.push_back(r);
    }
    if (repeated)
      sk.warnings.push_back("scenes[" + std::to_string(scene) + "] names " + std::to_string(repeated) +
                            " of its nodes more than once: each is taken once");
  }
  if (sk.roots.empty())
    for (int i = 0; i < n; ++i)
      if (sk.nodes[i].parent < 0) sk.roots.push_back(i);
  sk.update_world();
}

void read_skins(const tinygltf::Model& model, const std::string& file, const ModelReader& reader,
                WorkBudget& budget, Skeleton& sk) {
  const int n = static_cast<int>(sk.nodes.size());
  for (size_t s = 0; s < model.skins.size(); ++s) {
    const auto& src = model.skins[s];
    const std::string where = "skins[" + std::to_string(s) + "]";
    SkeletonSkin skin;
    skin.name = shortened_name(src.name);
    skin.skeleton = src.skeleton;
    if (skin.skeleton < -1 || skin.skeleton >= n) {
      // Recognition never reads it: a warning, and no root named.
      sk.warnings.push_back(where + ".skeleton names nodes[" + std::to_string(skin.skeleton) +
                            "], which does not exist: ignored");
      skin.skeleton = -1;
    }
    for (size_t j = 0; j < src.joints.size(); ++j) {
      int joint = src.joints[j];
      if (joint < 0 || joint >= n)
        fail(file, where + ".joints[" + std::to_string(j) + "] out of range (nodes[" + std::to_string(joint) + "])");
      sk.nodes[joint].is_joint = true;
      skin.joints.push_back(joint);
    }
    if (src.inverseBindMatrices >= 0) {
      auto v = reader.view(src.inverseBindMatrices, where + ".inverseBindMatrices");
      if (v.components != 16 || v.count < src.joints.size())
        fail(file, where + ".inverseBindMatrices is not one MAT4 per joint");
      if (v.data) budget.spend(src.joints.size());
      for (size_t j = 0; v.data && j < src.joints.size(); ++j) {
        mat4& m = skin.inverse_binds.emplace_back(1.0f);
        for (int c = 0; c < 16; ++c) m[c / 4][c % 4] = v.component(j, c);
      }
    }
    sk.skins.push_back(std::move(skin));
  }
}

// For a skinned primitive the vertices are in bind space; place them with the skin's top joint
// (its rest world times its inverse bind matrix), which is exact when the rest pose is the bind pose.
mat4 skinned_mesh_placement(const Skeleton& sk, int skin_index) {
  const auto& skin = sk.skins[skin_index];
  if (skin.joints.empty()) return mat4(1.0f);
  // An unweighted joint's inverse bind matrix moves no vertex, and some exporters leave it
  // inconsistent: prefer the top joint that carries weight.
  auto better = [&](size_t a, size_t b) {
    const auto& na = sk.nodes[skin.joints[a]];
    const auto& nb = sk.nodes[skin.joints[b]];
    if ((na.weighted == 1) != (nb.weighted == 1)) return na.weighted == 1;
    return na.depth < nb.depth;
  };
  size_t top = 0;
  for (size_t j = 1; j < skin.joints.size(); ++j)
    if (better(j, top)) top = j;
  const mat4 ibm = skin.inverse_binds.empty() ? mat4(1.0f) : skin.inverse_binds[top];
  return sk.nodes[skin.joints[top]].rest_world * ibm;
}

// Checks every mesh reference; returns the mesh nodes. Throws naming the bad index.
std::vector<int> mesh_nodes(const tinygltf::Model& model, const std::string& file, const Skeleton& sk) {
  std::vector<int> out;
  for (size_t i = 0; i < sk.nodes.size(); ++i) {
    const auto& node = sk.nodes[i];
    if (node.skin >= static_cast<int>(model.skins.size()))
      fail(file, "nodes[" + std::to_string(i) + "].skin names skins[" + std::to_string(node.skin) + "], which does not exist");
    if (node.mesh < 0) continue;
    if (node.mesh >= static_cast<int>(model.meshes.size()))
      fail(file, "nodes[" + std::to_string(i) + "].mesh names meshes[" + std::to_string(node.mesh) + "], which does not exist");
    out.push_back(static_cast<int>(i));
  }
  return out;
}

std::string primitive_name(int mesh, size_t p) {
  return "meshes[" + std::to_string(mesh) + "].primitives[" + std::to_string(p) + "]";
}

// The joints a JOINTS_n / WEIGHTS_n pair gives some weight to: indices into a skin's joint list
// (a fractional value counts as the index below it, as a cast does), each once, in the order the
// vertices first name them. A value that is no index into any skin of the file ends the list in
// `invalid`: whatever follows it cannot change which value a skin refuses first.
struct WeightedJoints {
  bool compressed = false;     // Draco or meshopt: nothing was read
  std::vector<uint32_t> joints;
  std::optional<float> invalid;
};

// One pass over a pair's elements (the same pair is read once however many nodes and skins use
// it); `seen` is all false and as long as the longest joint list of the file's skins (the caller
// clears what `joints` says). Throws when the two do not match.
WeightedJoints weighted_joints(const AccessorView& jv, const AccessorView& wv, std::vector<bool>& seen,
                               const std::string& file, const std::string& where,
                               const std::string& js, const std::string& ws, WorkBudget& budget) {
  WeightedJoints out;
  if (!jv.data || !wv.data) {
    out.compressed = true;
    return out;
  }
  if (jv.count != wv.count || jv.components != 4 || wv.components != 4)
    fail(file, where + ": " + js + " and " + ws + " do not match");
  budget.spend(jv.count);
  const size_t longest = seen.size();
  for (size_t e = 0; e < jv.count; ++e)
    for (int c = 0; c < 4; ++c) {
      if (!(wv.component(e, c) > 0.0f)) continue;
      const float joint = jv.component(e, c);
      // Negative, NaN or past every list (a float that large is no size_t either).
      if (!(joint >= 0.0f && joint < static_cast<float>(longest))) {
        out.invalid = joint;
        return out;
      }
      const auto index = static_cast<uint32_t>(joint);
      if (index >= longest) {  // a float just below `longest` that rounds to it
        out.invalid = joint;
        return out;
      }
      if (!seen[index]) {
        seen[index] = true;
        out.joints.push_back(index);
      }
    }
  return out;
}

// "joint 7" for a joint index as a file stores it; a value that is no index is printed as it is.
std::string joint_text(float joint) {
  if (joint >= 0.0f && joint < 9.2e18f) return std::to_string(static_cast<size_t>(joint));
  char text[32];
  std::snprintf(text, sizeof text, "%g", static_cast<double>(joint));
  return text;
}

// Marks joints that some vertex is weighted to (weighted = 1), the others of fully readable skins 0.
// Each (JOINTS, WEIGHTS) pair is read once and each (skin, pair) mapped once, however many nodes
// share the mesh; every visit of a primitive through a node costs one element of the budget.
void read_weights(const tinygltf::Model& model, const std::string& file, const ModelReader& reader,
                  const std::vector<int>& meshes, WorkBudget& budget, Skeleton& sk) {
  bool compressed = false;
  std::map<std::pair<int, int>, WeightedJoints> pairs;
  std::set<std::tuple<int, int, int>> mapped;  // (skin, JOINTS accessor, WEIGHTS accessor)
  size_t longest = 0;
  for (const auto& skin : model.skins) longest = std::max(longest, skin.joints.size());
  std::vector<bool> seen(longest, false);
  for (int i : meshes) {
    const auto& node = sk.nodes[i];
    if (node.skin < 0) continue;
    const auto& skin = model.skins[node.skin];
    const auto& mesh = model.meshes[node.mesh];
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      budget.spend(WorkBudget::kVisit);
      const auto& prim = mesh.primitives[p];
      for (int set = 0; set < 4; ++set) {
        const std::string js = "JOINTS_" + std::to_string(set), ws = "WEIGHTS_" + std::to_string(set);
        auto j = prim.attributes.find(js);
        auto w = prim.attributes.find(ws);
        if (j == prim.attributes.end() || w == prim.attributes.end()) break;
        const auto key = std::make_pair(j->second, w->second);
        auto known = pairs.find(key);
        if (known == pairs.end()) {
          const std::string where = primitive_name(node.mesh, p);
          auto jv = reader.view(j->second, where + "." + js);
          auto wv = reader.view(w->second, where + "." + ws);
          known = pairs.emplace(key, weighted_joints(jv, wv, seen, file, where, js, ws, budget)).first;
          for (uint32_t joint : known->second.joints) seen[joint] = false;
        }
        const WeightedJoints& weighted = known->second;
        if (weighted.compressed) {  // Draco-compressed: weights stay unknown
          compressed = true;
          continue;
        }
        if (!mapped.emplace(node.skin, key.first, key.second).second) continue;
        budget.spend(weighted.joints.size());
        auto refuse = [&](const std::string& joint) {
          fail(file, primitive_name(node.mesh, p) + "." + js + " names joint " + joint +
                         " of skins[" + std::to_string(node.skin) + "], which has " +
                         std::to_string(skin.joints.size()));
        };
        for (uint32_t joint : weighted.joints) {
          if (joint >= skin.joints.size()) refuse(std::to_string(joint));
          sk.nodes[skin.joints[joint]].weighted = 1;
        }
        if (weighted.invalid) refuse(joint_text(*weighted.invalid));
      }
    }
  }
  for (auto& node : sk.nodes)
    if (node.is_joint && node.weighted < 0 && !compressed) node.weighted = 0;
}

// A POSITION accessor's box: its min/max, else its elements' extent; nullopt when it has
// neither (no data, or not VEC3).
std::optional<std::pair<vec3, vec3>> position_box(const tinygltf::Accessor& acc, const AccessorView& v,
                                                  const std::string& file, const std::string& where,
                                                  WorkBudget& budget) {
  vec3 lo, hi;
  if (acc.minValues.size() >= 3 && acc.maxValues.size() >= 3) {
    // Doubles past the float range would be undefined to convert: refuse them as not finite.
    for (int c = 0; c < 3; ++c)
      for (double d : {acc.minValues[c], acc.maxValues[c]})
        if (!std::isfinite(d) || std::fabs(d) > std::numeric_limits<float>::max())
          fail(file, where + " bounds are not finite");
    lo = vec3(acc.minValues[0], acc.minValues[1], acc.minValues[2]);
    hi = vec3(acc.maxValues[0], acc.maxValues[1], acc.maxValues[2]);
  } else if (v.data && v.count > 0 && v.components == 3) {
    budget.spend(v.count);
    lo = hi = vec3(v.component(0, 0), v.component(0, 1), v.component(0, 2));
    for (size_t e = 1; e < v.count; ++e) {
      vec3 q(v.component(e, 0), v.component(e, 1), v.component(e, 2));
      lo = glm::min(lo, q);
      hi = glm::max(hi, q);
    }
  } else {
    return std::nullopt;
  }
  if (!is_finite(lo) || !is_finite(hi)) fail(file, where + " bounds are not finite");
  return std::make_pair(lo, hi);
}

// World-space mesh bounds in the rest pose, from each POSITION accessor's min/max. Each accessor's
// box and each skin's placement is worked out once, however many nodes share them.
void read_bounds(const tinygltf::Model& model, const std::string& file, const ModelReader& reader,
                 const std::vector<int>& meshes, WorkBudget& budget, Skeleton& sk) {
  std::map<int, std::optional<std::pair<vec3, vec3>>> boxes;  // POSITION accessor -> its box
  std::vector<std::optional<mat4>> placements(sk.skins.size());
  for (int i : meshes) {
    const auto& node = sk.nodes[i];
    mat4 placement = node.rest_world;
    if (node.skin >= 0) {
      auto& known = placements[node.skin];
      if (!known) known = skinned_mesh_placement(sk, node.skin);
      placement = *known;
    }
    const auto& mesh = model.meshes[node.mesh];
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      budget.spend(WorkBudget::kVisit);
      const auto& prim = mesh.primitives[p];
      auto pos = prim.attributes.find("POSITION");
      if (pos == prim.attributes.end()) continue;
      auto box = boxes.find(pos->second);
      if (box == boxes.end()) {
        const std::string where = primitive_name(node.mesh, p) + ".POSITION";
        auto v = reader.view(pos->second, where);
        box = boxes.emplace(pos->second, position_box(model.accessors[pos->second], v, file, where, budget)).first;
      }
      if (!box->second) continue;
      const auto& [lo, hi] = *box->second;
      for (int c = 0; c < 8; ++c)
        sk.bounds.add(transform_point(placement, vec3(c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z)));
    }
  }
}

// What the loader changed in the JSON before tinygltf read it, and what the reading must know.
struct Prepared {
  std::vector<uint8_t> bytes;      // the file with its JSON patched; empty: load it as it is
  std::map<int, size_t> dataless;  // meshopt fallback buffers -> the byteLength they declare
  std::vector<std::string> warnings;
};

// One byte as a data: URI, which tinygltf loads without complaint in place of a part that has no
// data or is broken but is never read.
constexpr const char* kStandInByte = "data:application/octet-stream;base64,AA==";

json* array_member(json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_array() ? &*it : nullptr;
}

// o[key] as a non-negative integer, or `absent` when it is missing or not one (tinygltf then
// refuses or ignores it as it would anyway).
long long index_member(const json& o, const char* key, long long absent) {
  auto it = o.is_object() ? o.find(key) : o.end();
  return it != o.end() && it->is_number_unsigned()
             ? static_cast<long long>(it->get<unsigned long long>())
             : absent;
}

// tinygltf 2.7 refuses a primitive whose index accessor has no bufferView, which is how
// KHR_draco_mesh_compression stores its indices. The server needs no indices, so drop them from
// Draco primitives and keep everything else (accessor min/max still give the bounds).
bool drop_draco_indices(json& j) {
  json* meshes = array_member(j, "meshes");
  if (!meshes) return false;
  bool changed = false;
  for (auto& mesh : *meshes) {
    json* prims = mesh.is_object() ? array_member(mesh, "primitives") : nullptr;
    if (!prims) continue;
    for (auto& prim : *prims)
      if (prim.is_object() && prim.contains("extensions") && prim["extensions"].is_object() &&
          prim["extensions"].contains("KHR_draco_mesh_compression"))
        changed |= prim.erase("indices") > 0;
  }
  return changed;
}

// A meshopt fallback buffer without a uri has no data anywhere: its bytes exist only once the
// compressed views are decoded, which the server never does. tinygltf would hand it the GLB's BIN
// chunk (and read the compressed streams as vertices) or refuse it in a .gltf; give it a stand-in
// byte instead and keep its declared size, so views on it are bounds-checked but never read.
bool stub_meshopt_fallbacks(json& j, std::map<int, size_t>& dataless) {
  json* buffers = array_member(j, "buffers");
  if (!buffers) return false;
  bool changed = false;
  for (size_t i = 0; i < buffers->size(); ++i) {
    json& b = (*buffers)[i];
    const long long length = index_member(b, "byteLength", -1);
    if (!b.is_object() || b.contains("uri") || length < 0 || !b.contains("extensions") ||
        !b["extensions"].is_object())
      continue;  // a buffer tinygltf loads (or refuses) as it is
    bool fallback = false;
    for (const char* name : {"EXT_meshopt_compression", "KHR_meshopt_compression"}) {
      auto ext = b["extensions"].find(name);
      fallback |= ext != b["extensions"].end() && ext->is_object() && ext->contains("fallback") &&
                  (*ext)["fallback"] == true;
    }
    if (!fallback) continue;
    dataless[static_cast<int>(i)] = static_cast<size_t>(length);
    b = json{{"byteLength", 1}, {"uri", kStandInByte}};
    changed = true;
  }
  return changed;
}

// In a GLB only buffers[0] may be the BIN chunk; a later buffer without a uri (or buffers[0] of 0
// bytes) is a placeholder whose data comes by other means (an extension), which the server never
// reads. tinygltf would
// copy the BIN chunk into each such buffer (and refuse one longer than the chunk); give it a
// stand-in byte and keep its declared size, as for a meshopt fallback.
bool stub_glb_placeholders(json& j, std::map<int, size_t>& dataless, std::vector<std::string>& warnings) {
  json* buffers = array_member(j, "buffers");
  if (!buffers) return false;
  bool changed = false;
  for (size_t i = 0; i < buffers->size(); ++i) {
    json& b = (*buffers)[i];
    const long long length = index_member(b, "byteLength", -1);
    if (!b.is_object() || b.contains("uri") || length < 0) continue;  // tinygltf refuses it as it is
    // buffers[0] is the BIN chunk, unless it is empty: tinygltf 2.7 then throws std::out_of_range
    // (data.at(0) of an empty vector) out of LoadBinaryFromMemory.
    if (i == 0 && length > 0) continue;
    if (dataless.count(static_cast<int>(i))) continue;                 // a meshopt fallback, stubbed
    dataless[static_cast<int>(i)] = static_cast<size_t>(length);
    b = json{{"byteLength", 1}, {"uri", kStandInByte}};
    warnings.push_back("buffers[" + std::to_string(i) + "] has no uri and " +
                       (i == 0 ? "0 bytes" : "only buffers[0] is the BIN chunk") + ": a placeholder, never read");
    changed = true;
  }
  return changed;
}

// three.js and Blender take buffer 0 of a GLB as the whole BIN chunk, whatever its byteLength says.
// tinygltf refuses a byteLength over the chunk's size, so declare the chunk's size; a view past the
// chunk is still refused when the skeleton reads it, naming the view.
bool fit_glb_buffer(json& j, size_t chunk, std::vector<std::string>& warnings) {
  json* buffers = array_member(j, "buffers");
  if (!buffers || buffers->empty() || chunk == 0) return false;
  json& b = (*buffers)[0];
  const long long length = index_member(b, "byteLength", -1);
  if (!b.is_object() || b.contains("uri") || length < 0 || static_cast<size_t>(length) <= chunk)
    return false;
  warnings.push_back("buffers[0].byteLength is " + std::to_string(length) +
                     " but the BIN chunk holds " + std::to_string(chunk) +
                     " bytes: buffer 0 is the whole chunk");
  b["byteLength"] = chunk;
  return true;
}

// How many bytes each buffer holds once loaded: the BIN chunk for a GLB's buffer 0 without uri,
// byteLength for the rest (0 when it has none).
std::vector<size_t> buffer_sizes(const json& j, size_t chunk, bool binary) {
  std::vector<size_t> sizes;
  auto it = j.find("buffers");
  if (it == j.end() || !it->is_array()) return sizes;
  for (const auto& b : *it) {
    const bool chunk_buffer = binary && sizes.empty() && b.is_object() && !b.contains("uri");
    sizes.push_back(chunk_buffer ? chunk : static_cast<size_t>(index_member(b, "byteLength", 0)));
  }
  return sizes;
}

// Why images[i] would make tinygltf refuse the file or read outside its buffer; "" when it would
// not.
std::string image_problem(const json& image, const std::string& where, const json& j,
                          const std::vector<size_t>& sizes) {
  if (!image.is_object()) return where + " is not an object";
  const bool has_view = image.contains("bufferView"), has_uri = image.contains("uri");
  if (has_view && has_uri) return where + " has both a uri and a bufferView";
  if (!has_view && !has_uri) return where + " has neither a uri nor a bufferView";
  if (has_uri) {
    if (!image["uri"].is_string()) return where + ".uri is not a string";
    const std::string uri = image["uri"];
    std::vector<unsigned char> data;
    std::string mime;
    if (!tinygltf::IsDataURI(uri))
      return "";  // a file; tinygltf only warns when it is missing or empty
    return tinygltf::DecodeDataURI(&data, mime, uri, 0, false)
               ? ""
               : where + ".uri is a data: URI that does not decode";
  }
  if (!image["bufferView"].is_number_integer()) return where + ".bufferView is not an index";
  const long long v = image["bufferView"].get<long long>();
  const auto views = j.find("bufferViews");
  const size_t n = views != j.end() && views->is_array() ? views->size() : 0;
  if (v < 0 || v >= static_cast<long long>(n))
    return where + ".bufferView names bufferViews[" + std::to_string(v) + "], which does not exist";
  const json& view = (*views)[static_cast<size_t>(v)];
  const std::string view_where = where + ".bufferView: bufferViews[" + std::to_string(v) + "]";
  const long long buffer = index_member(view, "buffer", -1);
  if (buffer < 0 || buffer >= static_cast<long long>(sizes.size()))
    return view_where + " names a buffer that does not exist";
  // Negative: a number past the range of long long, so past the end of any buffer too.
  const long long offset = index_member(view, "byteOffset", 0),
                  length = index_member(view, "byteLength", 0);
  const size_t size = sizes[buffer];
  if (offset < 0 || length < 0 || static_cast<size_t>(offset) > size ||
      static_cast<size_t>(length) > size - offset)
    return view_where + " runs past the end of buffers[" + std::to_string(buffer) + "]";
  return "";
}

// The server never decodes images: one that tinygltf would refuse becomes a stand-in and a warning
// instead of refusing a file whose skeleton is intact.
bool stub_broken_images(json& j, const std::vector<size_t>& sizes,
                        std::vector<std::string>& warnings) {
  json* images = array_member(j, "images");
  if (!images) return false;
  bool changed = false;
  for (size_t i = 0; i < images->size(); ++i) {
    const std::string problem =
        image_problem((*images)[i], "images[" + std::to_string(i) + "]", j, sizes);
    if (problem.empty()) continue;
    warnings.push_back(problem + ": the image is ignored");
    (*images)[i] = json{{"uri", kStandInByte}};
    changed = true;
  }
  return changed;
}

// `bytes` (a GLB) with its JSON chunk replaced by `text`; the BIN chunk and anything after it as
// they were. Empty when the result would not fit the header's 32-bit length.
std::vector<uint8_t> with_json_chunk(std::span<const uint8_t> bytes, const GltfParts& parts,
                                     std::string text) {
  while (text.size() % 4) text.push_back(' ');
  std::vector<uint8_t> out;
  const size_t rest = 20 + parts.json.size();
  const uint64_t whole = uint64_t(20) + text.size() + (bytes.size() - rest);
  if (whole > std::numeric_limits<uint32_t>::max()) return out;
  const uint32_t total = static_cast<uint32_t>(whole);
  const uint32_t new_length = static_cast<uint32_t>(text.size());
  out.insert(out.end(), bytes.begin(), bytes.begin() + 8);
  out.insert(out.end(), reinterpret_cast<const uint8_t*>(&total), reinterpret_cast<const uint8_t*>(&total) + 4);
  out.insert(out.end(), reinterpret_cast<const uint8_t*>(&new_length), reinterpret_cast<const uint8_t*>(&new_length) + 4);
  out.insert(out.end(), bytes.begin() + 16, bytes.begin() + 20);
  out.insert(out.end(), text.begin(), text.end());
  out.insert(out.end(), bytes.begin() + rest, bytes.end());
  return out;
}

// Patches the JSON where tinygltf would refuse what three.js and Blender load; see each step.
// Loading the file as it is (no patch) is always safe: tinygltf then refuses what it refuses.
// The pre-scan has bounded the JSON's depth (dump() recurses) and size.
Prepared prepare(std::span<const uint8_t> bytes, const GltfParts& parts) {
  const bool binary = parts.binary;
  Prepared out;
  if (parts.json.empty()) return out;
  json j = json::parse(parts.json, nullptr, false);
  if (!j.is_object()) return out;  // tinygltf says what is wrong with it
  // 1. Draco primitives: no indices.
  bool changed = drop_draco_indices(j);
  // 2. meshopt fallback buffers: a stand-in, never the BIN chunk.
  changed |= stub_meshopt_fallbacks(j, out.dataless);
  // 3. A GLB's buffer 0 is its whole BIN chunk (the rest: use_whole_bin_chunk), later buffers
  // without a uri are placeholders.
  if (binary) changed |= fit_glb_buffer(j, parts.bin.size(), out.warnings);
  if (binary) changed |= stub_glb_placeholders(j, out.dataless, out.warnings);
  // 4. Images tinygltf would refuse: stand-ins.
  changed |= stub_broken_images(j, buffer_sizes(j, parts.bin.size(), binary), out.warnings);
  if (!changed) return out;
  std::string text = j.dump(-1, ' ', false, json::error_handler_t::replace);
  out.bytes = binary ? with_json_chunk(bytes, parts, std::move(text))
                     : std::vector<uint8_t>(text.begin(), text.end());
  if (out.bytes.empty()) out = {};  // past 4 GB patched: tinygltf reads the file as it is
  return out;
}

// tinygltf copies byteLength bytes of the BIN chunk into buffer 0, but three.js and Blender slice
// views from the whole chunk, and some exporters append to it without updating byteLength: add the
// rest of the chunk, and warn when a view reaches past byteLength.
void use_whole_bin_chunk(tinygltf::Model& model, std::span<const uint8_t> chunk,
                         std::vector<std::string>& warnings) {
  if (model.buffers.empty() || !model.buffers[0].uri.empty()) return;
  auto& data = model.buffers[0].data;
  const size_t declared = data.size();
  if (chunk.size() <= declared) return;
  data.insert(data.end(), chunk.begin() + declared, chunk.end());
  for (size_t i = 0; i < model.bufferViews.size(); ++i) {
    const auto& bv = model.bufferViews[i];
    size_t end = 0;
    if (bv.buffer != 0 || (add_size(bv.byteOffset, bv.byteLength, end) && end <= declared)) continue;
    warnings.push_back(
        "buffers[0].byteLength is " + std::to_string(declared) + " but bufferViews[" +
        std::to_string(i) + "] ends at byte " + exact_sum(bv.byteOffset, bv.byteLength) +
        " of the " + std::to_string(chunk.size()) + "-byte BIN chunk: buffer 0 is the whole chunk");
    return;
  }
}

// "<where> names <what>s[<index>], which does not exist" when index is neither -1 (absent) nor in
// range.
void check_reference(int index, size_t count, const std::string& where, const char* what,
                     std::vector<std::string>& warnings) {
  if (index < -1 || index >= static_cast<int>(count))
    warnings.push_back(where + " names " + what + "[" + std::to_string(index) +
                       "], which does not exist");
}

// Broken references in what recognition never reads (materials, textures, morph targets) warn:
// the file loads as a viewer would show it, without that texture or morph.
void warn_unread_references(const tinygltf::Model& model, const ModelReader& reader,
                            const std::string& file, std::vector<std::string>& warnings) {
  for (size_t t = 0; t < model.textures.size(); ++t) {
    const std::string where = "textures[" + std::to_string(t) + "]";
    check_reference(model.textures[t].source, model.images.size(), where + ".source", "images",
                    warnings);
    check_reference(model.textures[t].sampler, model.samplers.size(), where + ".sampler",
                    "samplers", warnings);
  }
  for (size_t m = 0; m < model.materials.size(); ++m) {
    const auto& mat = model.materials[m];
    const std::string where = "materials[" + std::to_string(m) + "].";
    const std::pair<const char*, int> refs[] = {
        {"pbrMetallicRoughness.baseColorTexture", mat.pbrMetallicRoughness.baseColorTexture.index},
        {"pbrMetallicRoughness.metallicRoughnessTexture",
         mat.pbrMetallicRoughness.metallicRoughnessTexture.index},
        {"normalTexture", mat.normalTexture.index},
        {"occlusionTexture", mat.occlusionTexture.index},
        {"emissiveTexture", mat.emissiveTexture.index}};
    for (const auto& [name, index] : refs)
      check_reference(index, model.textures.size(), where + name, "textures", warnings);
  }
  std::map<int, std::string> failed;  // morph target accessors that are broken -> why
  for (size_t m = 0; m < model.meshes.size(); ++m)
    for (size_t p = 0; p < model.meshes[m].primitives.size(); ++p) {
      const auto& prim = model.meshes[m].primitives[p];
      const std::string where = primitive_name(static_cast<int>(m), p);
      check_reference(prim.material, model.materials.size(), where + ".material", "materials",
                      warnings);
      // One warning per primitive: a broken accessor count breaks every target alike. Each
      // accessor is checked once (a good one by the reader, a broken one here): a file may name
      // one accessor a million times.
      std::string first;
      size_t broken = 0;
      for (size_t t = 0; t < prim.targets.size(); ++t)
        for (const auto& entry : prim.targets[t]) {
          const std::string& attribute = entry.first;  // not a structured binding: clang 14's
          const int accessor = entry.second;          // lambdas cannot capture one
          auto user = [&] { return where + ".targets[" + std::to_string(t) + "]." + attribute; };
          if (accessor < 0 || accessor >= static_cast<int>(model.accessors.size())) {
            if (broken++ == 0)
              first = user() + " names accessors[" + std::to_string(accessor) + "], which does not exist (" +
                      std::to_string(model.accessors.size()) + " accessors)";
            continue;
          }
          if (auto known = failed.find(accessor); known != failed.end()) {
            if (broken++ == 0) first = known->second;
            continue;
          }
          try {
            reader.view_named(accessor, user);
          } catch (const AvatarLoadError& e) {
            std::string what = e.what();
            what.erase(0, file.size() + 2);  // "<file>: ", which the reader puts first
            if (broken++ == 0) first = what;
            failed.emplace(accessor, std::move(what));
          }
        }
      if (broken == 0) continue;
      warnings.push_back(
          first +
          (broken > 1 ? " (and " + std::to_string(broken - 1) + " more morph target accessors)"
                      : "") +
          ": the morph targets are ignored");
    }
}

// tinygltf's messages, with the kind of damage said first where tinygltf does not say it.
std::string explain_parse_error(const std::string& err) {
  if (err.empty()) return "glTF parse failed";
  if (err.find("File size mismatch") != std::string::npos) return "short buffer: " + err;
  if (err.find("File not found") != std::string::npos || err.find("Failed to load external") != std::string::npos)
    return "missing buffer: " + err;
  return err;
}

// What tinygltf's file callbacks answer from: the files the caller handed over, under the name
// tinygltf asks for (the uri percent-decoded, as tinygltf decodes it). Nothing else exists.
struct GivenFiles {
  std::map<std::string, const std::vector<uint8_t>*> buffers;
  std::set<std::string> images;
};

// tinygltf's own decoding of a uri before it looks for the file (dlib's urldecode, byte for byte:
// '+' is a space, "%XY" a byte, a bad hex digit counts as 0).
std::string percent_decoded(const std::string& uri) {
  auto hex = [](unsigned char c) -> unsigned {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return 0;
  };
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '+') {
      out += ' ';
    } else if (uri[i] == '%' && uri.size() > i + 2) {
      out += static_cast<char>((hex(uri[i + 1]) << 4) | hex(uri[i + 2]));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

GivenFiles given_files(const ExternalFiles& externals) {
  GivenFiles given;
  for (const auto& [uri, bytes] : externals.buffers) given.buffers.emplace(percent_decoded(uri), &bytes);
  for (const auto& uri : externals.images) given.images.insert(percent_decoded(uri));
  return given;
}

// tinygltf's file callbacks (FsCallbacks), which never touch the disk. tinygltf asks for
// "<base>/<uri>" and then "./<uri>"; the base is always "", so the first is the decoded uri.
bool given_exists(const std::string& path, void* user) {
  const auto* given = static_cast<const GivenFiles*>(user);
  return given->buffers.count(path) || given->images.count(path);
}

std::string given_path(const std::string& path, void*) { return path; }

bool given_read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  const auto* given = static_cast<const GivenFiles*>(user);
  if (auto it = given->buffers.find(path); it != given->buffers.end()) {
    out->assign(it->second->begin(), it->second->end());
    return true;
  }
  if (given->images.count(path)) {
    out->assign(1, 0);  // images are never decoded: a byte stands in so that tinygltf does not warn
    return true;
  }
  if (err) *err = "not given";
  return false;
}

bool nothing_written(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err = "the loader writes no file";
  return false;
}

// Runs tinygltf on the prepared file, its file callbacks answering from `given` only; its
// warnings go to `warnings`. Throws its error.
tinygltf::Model parse_model(std::span<const uint8_t> input, bool binary, const std::string& name,
                            const GivenFiles& given, std::vector<std::string>& warnings) {
  tinygltf::TinyGLTF gltf;
  gltf.SetImageLoader(skip_image, nullptr);
  gltf.SetFsCallbacks(tinygltf::FsCallbacks{given_exists, given_path, given_read, nothing_written,
                                            const_cast<GivenFiles*>(&given)});
  tinygltf::Model model;
  std::string err, warn;
  // split_gltf_file and load_from have checked the sizes: they fit tinygltf's 32-bit lengths.
  bool ok = false;
  try {
    ok = binary ? gltf.LoadBinaryFromMemory(&model, &err, &warn, input.data(),
                                            static_cast<unsigned>(input.size()), "")
                : gltf.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(input.data()),
                                           static_cast<unsigned>(input.size()), "");
  } catch (const std::exception& e) {
    // tinygltf throws only from the JSON parse (caught inside) and, in 2.7, from a bounds-checked
    // .at() the loader's patches avoid; whatever else escapes is a refusal, never a crash.
    fail(name, clip_long_runs(std::string("tinygltf failed: ") + e.what()));
  }
  if (!ok) fail(name, clip_long_runs(explain_parse_error(trim(err))));
  if (!warn.empty()) warnings.push_back(clip_long_runs(trim(warn)));
  return model;
}

// Why a (percent-decoded) uri cannot name a file beside the .gltf; "" when it can.
std::string uri_path_problem(const std::string& path) {
  if (path.empty()) return "is empty";
  if (path.find('\0') != std::string::npos) return "holds a NUL byte";
  if (path[0] == '/' || path[0] == '\\') return "is an absolute path";
  // "scheme:" (file:, http:, data: of a kind tinygltf does not decode, or a drive letter).
  size_t scheme = 0;
  while (scheme < path.size() && (std::isalnum(static_cast<unsigned char>(path[scheme])) ||
                                  path[scheme] == '+' || path[scheme] == '-' || path[scheme] == '.'))
    ++scheme;
  if (scheme > 0 && scheme < path.size() && path[scheme] == ':' &&
      std::isalpha(static_cast<unsigned char>(path[0])))
    return "is a URL";
  for (size_t at = 0; at <= path.size();) {
    size_t end = path.find_first_of("/\\", at);
    if (end == std::string::npos) end = path.size();
    if (path.compare(at, end - at, "..") == 0) return "leaves the folder of the .gltf (\"..\")";
    at = end + 1;
  }
  return "";
}

// A uri quoted in a message: at most 200 bytes, control characters as '?'.
std::string quoted(const std::string& uri) {
  std::string out = uri.size() > 200 ? uri.substr(0, 200) + "..." : uri;
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  return "\"" + out + "\"";
}

// Where a load's external files came from, for what a missing one's message says.
enum class FilesFrom { caller, folder, nowhere };

std::string missing_buffer(const GltfFileUri& f, FilesFrom from) {
  const std::string where = "missing buffer: buffers[" + std::to_string(f.index) + "].uri " + quoted(f.uri);
  const std::string problem = uri_path_problem(percent_decoded(f.uri));
  if (!problem.empty()) return where + " " + problem + ": only files beside the .gltf are read";
  switch (from) {
    case FilesFrom::folder: return where + " names no file in the folder of the .gltf";
    case FilesFrom::nowhere:
      return where + " names a file, and this file came without its folder: its buffers must be inside it";
    case FilesFrom::caller: break;
  }
  return where + " is not among the files given with it";
}

// The checked window of files a .gltf in `folder` may read: `relative` resolved (every symlink
// followed) must stay inside the folder and be a regular file.
std::optional<fs::path> file_inside(const fs::path& folder, const std::string& relative) {
  std::error_code ec;
  const fs::path p = fs::canonical(folder / relative, ec);
  if (ec) return std::nullopt;
  auto [f, q] = std::mismatch(folder.begin(), folder.end(), p.begin(), p.end());
  if (f != folder.end() || q == p.end()) return std::nullopt;
  if (!fs::is_regular_file(p, ec) || ec) return std::nullopt;
  return p;
}

// Reads a whole file of at most `max_bytes` (0: any size). Throws naming `path`.
std::vector<uint8_t> read_whole_file(const std::string& path, size_t max_bytes) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) fail(path, "no such file");
  const auto size = fs::file_size(path, ec);
  if (ec) fail(path, "cannot read: " + ec.message());
  if (max_bytes && size > max_bytes)
    fail(path, "file is " + std::to_string(size) + " bytes, over the limit of " + std::to_string(max_bytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open");
  std::vector<uint8_t> bytes(size);
  if (size && !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    fail(path, "cannot read");
  return bytes;
}

std::string over_total(uint64_t total, size_t limit) {
  return std::to_string(total) + " bytes with its external buffers and decoded data: URIs, over the limit of " +
         std::to_string(limit);
}

// read_external_files once the file is split and pre-scanned: `file_bytes` its size, `name` for
// messages.
ExternalFiles files_beside(size_t file_bytes, const GltfOutline& outline, const std::string& name,
                           const std::string& base_dir, const LoadOptions& options) {
  ExternalFiles out;
  if (outline.buffer_files.empty() && outline.image_files.empty()) return out;
  std::error_code ec;
  const fs::path folder = fs::canonical(base_dir.empty() ? "." : base_dir, ec);
  if (ec) return out;
  uint64_t total = file_bytes + outline.embedded_bytes;
  for (const auto& f : outline.buffer_files) {
    const std::string decoded = percent_decoded(f.uri);
    if (!uri_path_problem(decoded).empty()) continue;
    const auto path = file_inside(folder, decoded);
    if (!path) continue;
    const uint64_t size = fs::file_size(*path, ec);
    if (ec) continue;
    total += size;  // each buffer that names it is a copy in the model
    if (options.max_bytes && total > options.max_bytes) fail(name, over_total(total, options.max_bytes));
    if (out.buffers.count(f.uri)) continue;
    std::ifstream in(*path, std::ios::binary);
    std::vector<uint8_t> data(size);
    if (!in || (size && !in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(size))))
      continue;
    out.buffers.emplace(f.uri, std::move(data));
  }
  for (const auto& f : outline.image_files) {
    const std::string decoded = percent_decoded(f.uri);
    if (uri_path_problem(decoded).empty() && file_inside(folder, decoded)) out.images.insert(f.uri);
  }
  return out;
}

// The load itself, every entry point's: the container and the JSON checked, the bytes counted,
// then tinygltf with no file access but `externals`, then the skeleton read within a budget.
// `externals` are the caller's; with `folder` (FilesFrom::folder) they are read from there by
// read_external_files' rules once the pre-scan has named them.
Skeleton load_from(std::span<const uint8_t> bytes, const std::string& name, const ExternalFiles& externals,
                   FilesFrom from, const std::string& folder, const LoadOptions& options) {
  if (options.max_bytes && bytes.size() > options.max_bytes)
    fail(name, "file is " + std::to_string(bytes.size()) + " bytes, over the limit of " + std::to_string(options.max_bytes));
  if (bytes.empty()) fail(name, "empty file");
  if (bytes.size() > std::numeric_limits<uint32_t>::max())
    fail(name, "file is " + std::to_string(bytes.size()) + " bytes, over the 4 GB tinygltf can read");
  const GltfParts parts = split_gltf_file(bytes, name);
  const GltfOutline outline = prescan_gltf_json(parts, name, options);
  const ExternalFiles beside =
      from == FilesFrom::folder ? files_beside(bytes.size(), outline, name, folder, options) : ExternalFiles{};
  const GivenFiles given = given_files(from == FilesFrom::folder ? beside : externals);
  uint64_t total = bytes.size() + outline.embedded_bytes;
  size_t external_bytes = 0;
  std::set<std::string> counted;
  for (const auto& f : outline.buffer_files) {
    auto it = given.buffers.find(percent_decoded(f.uri));
    if (it == given.buffers.end()) fail(name, missing_buffer(f, from));
    total += it->second->size();
    if (counted.insert(it->first).second) external_bytes += it->second->size();
  }
  if (options.max_bytes && total > options.max_bytes) fail(name, over_total(total, options.max_bytes));
  Prepared prepared;
  try {
    prepared = prepare(bytes, parts);
  } catch (const json::exception&) {
    prepared = {};  // JSON shaped in a way the patches did not foresee: tinygltf reads it as it is
  }
  Skeleton sk;
  sk.source = name;
  sk.size_bytes = bytes.size() + external_bytes;  // what a client downloads
  tinygltf::Model model =
      parse_model(prepared.bytes.empty() ? bytes : std::span<const uint8_t>(prepared.bytes),
                  parts.binary, name, given, sk.warnings);
  sk.warnings.insert(sk.warnings.end(), prepared.warnings.begin(), prepared.warnings.end());
  for (const auto& [buffer, size] : prepared.dataless)
    model.buffers[buffer].data.clear();  // the stand-in byte
  if (parts.binary) use_whole_bin_chunk(model, parts.bin, sk.warnings);
  ModelReader reader(model, name, prepared.dataless);
  WorkBudget budget(name, options.max_elements_read);
  read_nodes(model, name, sk);
  read_skins(model, name, reader, budget, sk);
  const auto meshes = mesh_nodes(model, name, sk);
  if (options.read_weights) read_weights(model, name, reader, meshes, budget, sk);
  read_bounds(model, name, reader, meshes, budget, sk);
  warn_unread_references(model, reader, name, sk.warnings);
  sk.vrm = read_vrm_humanoid(model, static_cast<int>(sk.nodes.size()), name);
  if (sk.bounds.valid) {
    sk.height = sk.bounds.size().y;
  } else {
    // No mesh (a VRM bone map over plain nodes): the joints' own extent stands in for the body.
    for (const auto& node : sk.nodes) sk.bounds.add(node.world_position());
    sk.height = sk.bounds.size().y;
  }
  return sk;
}

}  // namespace

Skeleton load_skeleton_from_memory(std::span<const uint8_t> bytes, const std::string& name,
                                   const ExternalFiles& externals, const LoadOptions& options) {
  return load_from(bytes, name, externals, FilesFrom::caller, "", options);
}

Skeleton load_skeleton_from_memory(std::span<const uint8_t> bytes, const std::string& name,
                                   const std::string& base_dir, const LoadOptions& options) {
  return load_from(bytes, name, {}, base_dir.empty() ? FilesFrom::nowhere : FilesFrom::folder, base_dir, options);
}

ExternalFiles read_external_files(const std::string& gltf_path, const LoadOptions& options) {
  const std::vector<uint8_t> bytes = read_whole_file(gltf_path, options.max_bytes);
  if (bytes.empty()) fail(gltf_path, "empty file");
  const GltfOutline outline = prescan_gltf_json(split_gltf_file(bytes, gltf_path), gltf_path, options);
  return files_beside(bytes.size(), outline, gltf_path, fs::path(gltf_path).parent_path().string(), options);
}

Skeleton load_skeleton(const std::string& path, const LoadOptions& options) {
  const std::vector<uint8_t> bytes = read_whole_file(path, options.max_bytes);
  return load_from(bytes, path, {}, FilesFrom::folder, fs::path(path).parent_path().string(), options);
}

}  // namespace embody
