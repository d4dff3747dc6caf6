#include <embody/avatar/gltf_prescan.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cctype>
#include <cstring>
#include <limits>

namespace embody {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw AvatarLoadError(file + ": " + what);
}

uint32_t read_u32(std::span<const uint8_t> bytes, size_t at) {
  uint32_t v;
  std::memcpy(&v, bytes.data() + at, 4);  // GLB is little-endian, as every machine we run on
  return v;
}

constexpr uint64_t kTwoTo53 = uint64_t(1) << 53;  // past this a JSON number is no exact integer
constexpr uint64_t kInt32Max = std::numeric_limits<int32_t>::max();
constexpr size_t kLongestFileUri = 4096;  // PATH_MAX: no longer uri names a file

// What the pre-scan counts: the root's arrays, then the totals over their members.
enum Kind : uint8_t {
  kNodes, kAccessors, kMeshes, kBufferViews, kBuffers, kImages, kTextures, kSamplers, kMaterials,
  kAnimations, kSkins, kScenes, kCameras,
  kTopKinds,
  kPrimitives = kTopKinds, kMorphTargets, kSkinJoints, kAnimationChannels,
  kKinds
};

constexpr std::array<const char*, kKinds> kKindNames = {
    "nodes", "accessors", "meshes", "bufferViews", "buffers", "images", "textures", "samplers",
    "materials", "animations", "skins", "scenes", "cameras", "mesh primitives", "morph targets",
    "skin joints", "animation channels and samplers"};

size_t limit_of(Kind kind, const LoadOptions& o) {
  switch (kind) {
    case kNodes: return o.max_nodes;
    case kAccessors: return o.max_accessors;
    case kMeshes: return o.max_meshes;
    case kBufferViews: return o.max_buffer_views;
    case kBuffers: return o.max_buffers;
    case kImages: return o.max_images;
    case kTextures: return o.max_textures;
    case kSamplers: return o.max_samplers;
    case kMaterials: return o.max_materials;
    case kAnimations: return o.max_animations;
    case kSkins: return o.max_skins;
    case kScenes: return o.max_scenes;
    case kCameras: return o.max_cameras;
    case kPrimitives: return o.max_primitives;
    case kMorphTargets: return o.max_morph_targets;
    case kSkinJoints: return o.max_skin_joints;
    case kAnimationChannels: return o.max_animation_channels;
    case kKinds: break;
  }
  return 0;
}

int top_kind(const std::string& key) {
  for (int k = 0; k < kTopKinds; ++k)
    if (key == kKindNames[k]) return k;
  return -1;
}

// Where a container sits in the glTF layout, as far as the checks need to know.
enum class Role : uint8_t {
  other,       // nothing inside is checked (only depth and values count)
  extension,   // inside extras or extensions: tinygltf copies all of it into Values
  root,
  top_array,   // root.<kind>
  item,        // root.<kind>[i]
  mesh_primitives, primitive, primitive_targets, attributes, target,
  skin_joints, animation_list, scene_nodes, node_children,
  sparse, sparse_indices, sparse_values,
};

// What a number in some place must be.
enum class Field : uint8_t {
  none,
  size,      // a byte count or offset tinygltf keeps as size_t: 0 .. 2^53
  size32,    // one tinygltf keeps as int: 0 .. 2^31 - 1
  count,     // accessors[i].count: 0 .. 2^53, checked against the buffers at the end
  index,     // tinygltf keeps it as int: an integer inside int32 (negative: absent or refused later)
};

struct Frame {
  Role role = Role::other;
  Kind kind = kKinds;
  bool object = false;
  size_t index = 0;  // arrays: elements so far (the current one is index - 1)
  std::string key;   // objects: the current key
};

struct AccessorRecord {
  uint64_t count = 0, byte_offset = 0, sparse_count = 0;
  bool has_view = false, sparse = false;
  uint64_t component_type = 0;
  int components = 0;
};

struct BufferRecord {
  uint64_t byte_length = 0;
  bool has_uri = false;
};

int components_of(const std::string& type) {
  static const std::pair<const char*, int> kTypes[] = {{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3},
                                                       {"VEC4", 4},   {"MAT2", 4}, {"MAT3", 9},
                                                       {"MAT4", 16}};
  for (const auto& [name, n] : kTypes)
    if (type == name) return n;
  return 0;
}

int component_bytes(uint64_t type) {
  switch (type) {
    case 5120: case 5121: return 1;
    case 5122: case 5123: return 2;
    case 5124: case 5125: case 5126: return 4;
    case 5130: return 8;
  }
  return 0;
}

// The bytes a data: URI decodes to, at most (base64: 3 per 4 characters).
uint64_t data_uri_bytes(const std::string& uri) {
  const size_t comma = uri.find(',');
  if (comma == std::string::npos) return 0;
  const uint64_t payload = uri.size() - comma - 1;
  const bool base64 = uri.substr(0, comma).find(";base64") != std::string::npos;
  return base64 ? payload / 4 * 3 + 3 : payload;
}

uint64_t saturating_add(uint64_t a, uint64_t b) {
  uint64_t sum;
  return __builtin_add_overflow(a, b, &sum) ? std::numeric_limits<uint64_t>::max() : sum;
}

// The SAX handler: nlohmann's sax_parse drives it without recursion. A callback that returns
// false stops the parse at once; `error_` then says why.
class Prescan {
 public:
  using number_integer_t = json::number_integer_t;
  using number_unsigned_t = json::number_unsigned_t;
  using number_float_t = json::number_float_t;
  using string_t = json::string_t;
  using binary_t = json::binary_t;

  Prescan(const GltfParts& parts, const LoadOptions& options, GltfOutline& out)
      : parts_(parts), options_(options), out_(out) {
    max_depth_ = options.max_json_depth ? options.max_json_depth : LoadOptions{}.max_json_depth;
  }

  const std::string& error() const { return error_; }

  bool null() { return arrive(); }
  bool boolean(bool) { return arrive(); }
  bool binary(binary_t&) { return arrive(); }
  bool number_integer(number_integer_t v) {  // nlohmann: numbers written with a '-' ("-0" too)
    if (v >= 0) return number_unsigned(static_cast<number_unsigned_t>(v));
    return arrive() && number(field(), [&] { return std::to_string(v); }, Sign::negative, v, 0);
  }
  bool number_unsigned(number_unsigned_t v) {
    if (!arrive()) return false;
    if (!number(field(), [&] { return std::to_string(v); }, Sign::unsigned_, 0, v)) return false;
    record_unsigned(v);
    return true;
  }
  bool number_float(number_float_t, const string_t& text) {
    return arrive() && number(field(), [&] { return text; }, Sign::fractional, 0, 0);
  }
  bool string(string_t& s) {
    if (!arrive()) return false;
    record_string(s);
    return true;
  }
  bool start_object(size_t) { return open(true); }
  bool start_array(size_t) { return open(false); }
  bool key(string_t& k) {
    frames_.back().key = k;
    return true;
  }
  bool end_object() { return close(); }
  bool end_array() { return close(); }
  bool parse_error(size_t, const std::string&, const nlohmann::detail::exception& e) {
    // nlohmann quotes the token it stopped at, which may be megabytes of an unterminated string.
    std::string what = e.what();
    if (what.size() > 300) what = what.substr(0, 300) + "...";
    if (error_.empty()) error_ = "invalid JSON: " + what;
    return false;
  }

  // The checks that need the whole text: counts against limits, accessors against the buffers.
  bool finish() {
    if (!root_object_) return stop("the JSON text is not an object");
    for (int k = 0; k < kKinds; ++k) {
      const size_t limit = limit_of(static_cast<Kind>(k), options_);
      if (limit && counts_[k] > limit)
        return stop(std::to_string(counts_[k]) + " " + kKindNames[k] + ", over the limit of " +
                    std::to_string(limit));
    }
    uint64_t capacity = parts_.bin.size();
    for (const auto& b : buffers_) capacity = saturating_add(capacity, b.byte_length);
    const std::string held = " bytes)";
    for (size_t i = 0; i < accessors_.size(); ++i) {
      const auto& a = accessors_[i];
      const std::string where = "accessors[" + std::to_string(i) + "]";
      const uint64_t element =
          std::max<uint64_t>(1, uint64_t(component_bytes(a.component_type)) * a.components);
      if (a.has_view && a.count > capacity / element)
        return stop(where + ".count is " + std::to_string(a.count) +
                    ", more than the file's buffers could hold (" + std::to_string(capacity) + held);
      if (a.has_view && a.byte_offset > capacity)
        return stop(where + ".byteOffset is " + std::to_string(a.byte_offset) +
                    ", past the end of the file's buffers (" + std::to_string(capacity) + held);
      if (!a.has_view && a.count > std::numeric_limits<uint32_t>::max())
        return stop(where + ".count is " + std::to_string(a.count) +
                    ", more than any mesh can index (4294967295)");
      if (a.sparse && a.sparse_count > a.count)
        return stop(where + ".sparse.count is " + std::to_string(a.sparse_count) +
                    ", more than the accessor's count (" + std::to_string(a.count) + ")");
      if (a.sparse && a.sparse_count > capacity / element)
        return stop(where + ".sparse.count is " + std::to_string(a.sparse_count) +
                    ", more than the file's buffers could hold (" + std::to_string(capacity) + held);
    }
    out_.nodes = counts_[kNodes], out_.accessors = counts_[kAccessors];
    out_.meshes = counts_[kMeshes], out_.primitives = counts_[kPrimitives];
    out_.morph_targets = counts_[kMorphTargets], out_.skins = counts_[kSkins];
    out_.skin_joints = counts_[kSkinJoints], out_.buffer_views = counts_[kBufferViews];
    out_.buffers = counts_[kBuffers], out_.images = counts_[kImages];
    out_.textures = counts_[kTextures], out_.samplers = counts_[kSamplers];
    out_.materials = counts_[kMaterials], out_.animations = counts_[kAnimations];
    out_.animation_channels = counts_[kAnimationChannels], out_.scenes = counts_[kScenes];
    out_.cameras = counts_[kCameras];
    return true;
  }

 private:
  bool stop(std::string why) {
    if (error_.empty()) error_ = std::move(why);
    return false;
  }

  // "meshes[2].primitives[0].indices": where the value now arriving sits (keys cut to 64 bytes).
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (f.object) {
        if (!p.empty()) p += ".";
        p += f.key.size() <= 64 ? f.key : f.key.substr(0, 64) + "...";
      } else {
        p += "[" + std::to_string(f.index ? f.index - 1 : 0) + "]";
      }
    }
    return p.empty() ? "the root" : p;
  }

  bool in_extension() const {
    if (frames_.empty()) return false;
    const Frame& p = frames_.back();
    return p.role == Role::extension ||
           (p.object && (p.key == "extras" || p.key == "extensions"));
  }

  // Every value passes here first: counted, and counted as a member of the array it is in.
  bool arrive() {
    if (options_.max_json_values && ++out_.values > options_.max_json_values)
      return stop("the JSON holds more than " + std::to_string(options_.max_json_values) +
                  " values, the limit");
    if (in_extension() && options_.max_extension_values &&
        ++out_.extension_values > options_.max_extension_values)
      return stop("extras and extensions hold more than " +
                  std::to_string(options_.max_extension_values) + " values, the limit");
    if (frames_.empty()) return true;
    Frame& p = frames_.back();
    if (p.object) return true;
    ++p.index;
    switch (p.role) {
      case Role::top_array:
        ++counts_[p.kind];
        // Records only while within the limit (finish() refuses past it).
        if (p.kind == kAccessors && within(kAccessors)) accessors_.emplace_back();
        if (p.kind == kBuffers && within(kBuffers)) buffers_.emplace_back();
        break;
      case Role::mesh_primitives: ++counts_[kPrimitives]; break;
      case Role::primitive_targets: ++counts_[kMorphTargets]; break;
      case Role::skin_joints: ++counts_[kSkinJoints]; break;
      case Role::animation_list: ++counts_[kAnimationChannels]; break;
      default: break;
    }
    return true;
  }

  bool within(Kind kind) const {
    const size_t limit = limit_of(kind, options_);
    return !limit || counts_[kind] <= limit;
  }

  Role child_role(bool object, Kind& kind) {
    if (frames_.empty()) return object ? Role::root : Role::other;
    const Frame& p = frames_.back();
    if (in_extension()) return Role::extension;
    const std::string& key = p.key;
    kind = p.kind;
    switch (p.role) {
      case Role::root: {
        const int k = object ? -1 : top_kind(key);
        if (k < 0) return Role::other;
        if (seen_[k]) {
          stop("the JSON has two \"" + key + "\" members");
          return Role::other;
        }
        seen_[k] = true;
        kind = static_cast<Kind>(k);
        return Role::top_array;
      }
      case Role::top_array: return object ? Role::item : Role::other;
      case Role::item:
        if (object) return p.kind == kAccessors && key == "sparse" ? Role::sparse : Role::other;
        if (p.kind == kMeshes && key == "primitives") return Role::mesh_primitives;
        if (p.kind == kSkins && key == "joints") return Role::skin_joints;
        if (p.kind == kAnimations && (key == "channels" || key == "samplers"))
          return Role::animation_list;
        if (p.kind == kScenes && key == "nodes") return Role::scene_nodes;
        if (p.kind == kNodes && key == "children") return Role::node_children;
        return Role::other;
      case Role::mesh_primitives: return object ? Role::primitive : Role::other;
      case Role::primitive:
        if (!object && key == "targets") return Role::primitive_targets;
        return object && key == "attributes" ? Role::attributes : Role::other;
      case Role::primitive_targets: return object ? Role::target : Role::other;
      case Role::sparse:
        if (object && key == "indices") return Role::sparse_indices;
        return object && key == "values" ? Role::sparse_values : Role::other;
      default: return Role::other;
    }
  }

  bool open(bool object) {
    if (!arrive()) return false;
    if (frames_.size() + 1 > max_depth_)
      return stop("the JSON nests deeper than " + std::to_string(max_depth_) + " levels (at " +
                  path() + ")");
    Frame f;
    f.object = object;
    if (frames_.empty()) root_object_ = object;
    f.role = child_role(object, f.kind);
    if (!error_.empty()) return false;
    frames_.push_back(std::move(f));
    out_.depth = std::max(out_.depth, frames_.size());
    return true;
  }

  bool close() {
    const Frame& f = frames_.back();
    if (f.role == Role::item && f.kind == kBuffers && frames_.size() >= 2) {
      const size_t i = frames_[frames_.size() - 2].index - 1;
      // tinygltf copies the BIN chunk into every GLB buffer without a uri: the first is the
      // chunk (the file's own bytes), each further one a copy.
      if (parts_.binary && i < buffers_.size() && !buffers_[i].has_uri && uri_less_++ > 0)
        out_.embedded_bytes = saturating_add(
            out_.embedded_bytes, std::min<uint64_t>(buffers_[i].byte_length, parts_.bin.size()));
    }
    frames_.pop_back();
    return true;
  }

  // The field the arriving scalar is, from where it sits.
  Field field() const {
    if (frames_.empty()) return Field::none;
    const Frame& p = frames_.back();
    if (!p.object) {
      const bool indices = p.role == Role::skin_joints || p.role == Role::scene_nodes ||
                           p.role == Role::node_children;
      return indices ? Field::index : Field::none;
    }
    const std::string& k = p.key;
    switch (p.role) {
      case Role::root: return k == "scene" ? Field::index : Field::none;
      case Role::item:
        switch (p.kind) {
          case kAccessors:
            if (k == "count") return Field::count;
            if (k == "byteOffset") return Field::size;
            return k == "bufferView" ? Field::index : Field::none;
          case kBufferViews:
            if (k == "byteOffset" || k == "byteLength" || k == "byteStride") return Field::size;
            return k == "buffer" ? Field::index : Field::none;
          case kBuffers: return k == "byteLength" ? Field::size : Field::none;
          case kImages: return k == "bufferView" ? Field::index : Field::none;
          case kNodes:
            return k == "mesh" || k == "skin" || k == "camera" ? Field::index : Field::none;
          case kSkins:
            return k == "skeleton" || k == "inverseBindMatrices" ? Field::index : Field::none;
          case kTextures: return k == "source" || k == "sampler" ? Field::index : Field::none;
          default: return Field::none;
        }
      case Role::primitive:
        return k == "indices" || k == "material" || k == "mode" ? Field::index : Field::none;
      case Role::attributes:
      case Role::target: return Field::index;
      case Role::sparse: return k == "count" ? Field::size32 : Field::none;
      case Role::sparse_indices:
      case Role::sparse_values:
        if (k == "byteOffset") return Field::size32;
        return k == "bufferView" || k == "componentType" ? Field::index : Field::none;
      default: return Field::none;
    }
  }

  enum class Sign { unsigned_, negative, fractional };

  // Checks a number against what its field allows; `text` makes its printed form on failure.
  template <class Text>
  bool number(Field f, const Text& text, Sign sign, int64_t negative, uint64_t value) {
    if (f == Field::none) return true;
    if (sign == Sign::fractional) return stop(path() + " is " + text() + ", not an integer");
    if (f == Field::index) {
      if (sign == Sign::negative ? negative < std::numeric_limits<int32_t>::min() : value > kInt32Max)
        return stop(path() + " is " + text() + ", not an index (outside 32 bits)");
      return true;
    }
    if (sign == Sign::negative) return stop(path() + " is " + text() + ", negative");
    if (f == Field::size32 && value > kInt32Max)
      return stop(path() + " is " + text() + ", over 2147483647");
    if (f == Field::size && value > kTwoTo53)
      return stop(path() + " is " + text() + ", over 2^53 (past the end of any buffer)");
    return true;  // a count is checked against the buffers at the end
  }

  AccessorRecord* accessor_here(size_t up) {
    // frames_[size - 1 - up] is accessors[i]: its parent array's index says which.
    if (frames_.size() < up + 2) return nullptr;
    const Frame& item = frames_[frames_.size() - 1 - up];
    const Frame& array = frames_[frames_.size() - 2 - up];
    if (item.role != Role::item || item.kind != kAccessors) return nullptr;
    const size_t i = array.index - 1;
    return i < accessors_.size() ? &accessors_[i] : nullptr;
  }

  BufferRecord* buffer_here() {
    if (frames_.size() < 2) return nullptr;
    const Frame& item = frames_.back();
    if (item.role != Role::item || item.kind != kBuffers) return nullptr;
    const size_t i = frames_[frames_.size() - 2].index - 1;
    return i < buffers_.size() ? &buffers_[i] : nullptr;
  }

  void record_unsigned(uint64_t v) {
    if (frames_.empty()) return;  // the whole text is one number
    const Frame& p = frames_.back();
    if (!p.object) return;
    if (p.role == Role::item && p.kind == kAccessors) {
      AccessorRecord* a = accessor_here(0);
      if (!a) return;
      if (p.key == "count") a->count = v;
      else if (p.key == "byteOffset") a->byte_offset = v;
      else if (p.key == "bufferView") a->has_view = true;
      else if (p.key == "componentType") a->component_type = v;
    } else if (p.role == Role::sparse && p.key == "count") {
      if (AccessorRecord* a = accessor_here(1)) a->sparse = true, a->sparse_count = v;
    } else if (p.role == Role::item && p.kind == kBuffers && p.key == "byteLength") {
      if (BufferRecord* b = buffer_here()) b->byte_length = v;
    }
  }

  void record_string(const std::string& s) {
    if (frames_.empty()) return;  // the whole text is one string
    const Frame& p = frames_.back();
    if (!p.object || p.role != Role::item) return;
    if (p.kind == kAccessors && p.key == "type") {
      if (AccessorRecord* a = accessor_here(0)) a->components = components_of(s);
      return;
    }
    if (p.key != "uri" || (p.kind != kBuffers && p.kind != kImages)) return;
    const size_t index = frames_[frames_.size() - 2].index - 1;
    if (s.rfind("data:", 0) == 0) {
      out_.embedded_bytes = saturating_add(out_.embedded_bytes, data_uri_bytes(s));
    } else if (p.kind == kBuffers) {
      auto& files = out_.buffer_files;
      if (!files.empty() && files.back().index == index) files.pop_back();  // a repeated key: the last counts
      files.push_back({index, s});
    } else if (s.size() <= kLongestFileUri) {
      auto& files = out_.image_files;
      if (!files.empty() && files.back().index == index) files.pop_back();
      files.push_back({index, s});
    }
    if (p.kind == kBuffers)
      if (BufferRecord* b = buffer_here()) b->has_uri = true;
  }

  const GltfParts& parts_;
  const LoadOptions& options_;
  GltfOutline& out_;
  size_t max_depth_ = 64;
  std::vector<Frame> frames_;
  std::array<size_t, kKinds> counts_{};
  std::array<bool, kTopKinds> seen_{};
  std::vector<AccessorRecord> accessors_;
  std::vector<BufferRecord> buffers_;
  size_t uri_less_ = 0;
  bool root_object_ = false;
  std::string error_;
};

}  // namespace

GltfParts split_gltf_file(std::span<const uint8_t> bytes, const std::string& name) {
  GltfParts parts;
  parts.binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  if (!parts.binary) {
    size_t first = 0;
    while (first < bytes.size() && std::isspace(bytes[first])) ++first;
    if (first == bytes.size() || bytes[first] != '{')
      fail(name, "not a glTF file (neither GLB magic nor a JSON object)");
    parts.json = std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return parts;
  }
  if (bytes.size() < 12)
    fail(name, "truncated GLB: " + std::to_string(bytes.size()) + " bytes, the header alone needs 12");
  // All sums below are in 64 bits: a 32-bit length near 2^32 cannot wrap them.
  const uint64_t length = read_u32(bytes, 8);
  if (length > bytes.size())
    fail(name, "truncated GLB: the header says " + std::to_string(length) + " bytes, the file has " +
                   std::to_string(bytes.size()));
  if (length < 20)
    fail(name, "truncated GLB: the header says " + std::to_string(length) +
                   " bytes, the header and the JSON chunk's header need 20");
  const uint64_t json_length = read_u32(bytes, 12);
  if (std::memcmp(bytes.data() + 16, "JSON", 4) != 0) fail(name, "GLB: the first chunk is not JSON");
  if (json_length == 0) fail(name, "GLB: the JSON chunk is empty");
  const uint64_t json_end = 20 + json_length;
  if (json_end > length)
    fail(name, "GLB: the JSON chunk's " + std::to_string(json_length) +
                   " bytes run past the file's length (" + std::to_string(length) + " bytes)");
  parts.json = std::string_view(reinterpret_cast<const char*>(bytes.data()) + 20, json_length);
  const uint64_t rest = length - json_end;
  if (rest == 0) return parts;
  if (rest < 8)
    fail(name, "GLB: " + std::to_string(rest) + " bytes after the JSON chunk, too few for a chunk header");
  const uint64_t chunk_length = read_u32(bytes, json_end);
  if (chunk_length > rest - 8)
    fail(name, "GLB: the chunk after the JSON chunk says " + std::to_string(chunk_length) +
                   " bytes, " + std::to_string(rest - 8) + " are left in the file's length");
  if (std::memcmp(bytes.data() + json_end + 4, "BIN\0", 4) == 0)
    parts.bin = bytes.subspan(json_end + 8, chunk_length);
  return parts;  // a second chunk that is not BIN: tinygltf refuses it
}

GltfOutline prescan_gltf_json(const GltfParts& parts, const std::string& name,
                              const LoadOptions& options) {
  if (options.max_json_bytes && parts.json.size() > options.max_json_bytes)
    fail(name, "the JSON text is " + std::to_string(parts.json.size()) +
                   " bytes, over the limit of " + std::to_string(options.max_json_bytes));
  GltfOutline out;
  Prescan scan(parts, options, out);
  bool ok = false;
  try {
    ok = json::sax_parse(parts.json.begin(), parts.json.end(), &scan) && scan.finish();
  } catch (const json::exception& e) {
    fail(name, std::string("invalid JSON: ") + e.what());
  }
  if (!ok) fail(name, scan.error().empty() ? "invalid JSON" : scan.error());
  return out;
}

}  // namespace embody
