#include "worker/worker_format.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include <embody/protocol/message_parse.hpp>

namespace embody::worker {

namespace {

using nlohmann::json;

// Thrown inside decode_answer / decode_request with the first problem; caught at their top.
struct Invalid : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] void invalid(const std::string& what) { throw Invalid(what); }

// ---- writing ----

json vec_json(const vec3& v) { return {v.x, v.y, v.z}; }
json quat_json(const quat& q) { return {q.x, q.y, q.z, q.w}; }
json mat_json(const mat4& m) {
  json a = json::array();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) a.push_back(m[c][r]);
  return a;
}

json skeleton_json(const Skeleton& sk) {
  json nodes = json::array();
  for (const auto& n : sk.nodes)
    nodes.push_back({{"name", n.name},
                     {"parent", n.parent},
                     {"children", n.children},
                     {"t", vec_json(n.rest.translation)},
                     {"r", quat_json(n.rest.rotation)},
                     {"s", vec_json(n.rest.scale)},
                     {"local", mat_json(n.rest_local)},
                     {"from_matrix", n.from_matrix},
                     {"joint", n.is_joint},
                     {"mesh", n.mesh},
                     {"skin", n.skin},
                     {"weighted", n.weighted}});
  json skins = json::array();
  for (const auto& s : sk.skins) {
    json binds = json::array();
    for (const auto& m : s.inverse_binds) binds.push_back(mat_json(m));
    skins.push_back({{"name", s.name}, {"joints", s.joints}, {"inverse_binds", binds}, {"skeleton", s.skeleton}});
  }
  json j = {{"source", sk.source},
            {"size_bytes", sk.size_bytes},
            {"nodes", nodes},
            {"roots", sk.roots},
            {"skins", skins},
            {"bounds", {{"min", vec_json(sk.bounds.min)}, {"max", vec_json(sk.bounds.max)}, {"valid", sk.bounds.valid}}},
            {"height", sk.height},
            {"warnings", sk.warnings}};
  if (sk.vrm) j["vrm"] = {{"version", sk.vrm->version}, {"bones", sk.vrm->bones}};
  return j;
}

json humanoid_json(const HumanoidMap& m) {
  json evidence = json::array();
  for (const auto& e : m.evidence)
    evidence.push_back({{"confidence", e.confidence}, {"chose", e.chose}, {"disagreed", e.disagreed}});
  json votes = json::array();
  for (const auto& v : m.sides.votes) votes.push_back({{"cue", v.cue}, {"weight", v.weight}, {"agrees", v.agrees}});
  return {{"humanoid", m.humanoid},
          {"reason", m.reason},
          {"strategy", m.strategy},
          {"nodes", m.nodes},
          {"forward", vec_json(m.forward)},
          {"up", vec_json(m.up)},
          {"names_mirrored", m.names_mirrored},
          {"pose", m.pose},
          {"size_bytes", m.size_bytes},
          {"warnings", m.warnings},
          {"evidence", evidence},
          {"sides",
           {{"confidence", m.sides.confidence},
            {"arms", m.sides.arms},
            {"legs", m.sides.legs},
            {"facing_from", m.sides.facing_from},
            {"low_confidence", m.sides.low_confidence},
            {"votes", votes}}},
          {"not_found", m.not_found}};
}

const char* outcome_name(WorkerAnswer::Outcome o) {
  switch (o) {
    case WorkerAnswer::Outcome::loaded: return "loaded";
    case WorkerAnswer::Outcome::bad_model: return "bad_model";
    case WorkerAnswer::Outcome::not_humanoid: return "not_humanoid";
    case WorkerAnswer::Outcome::uris: return "uris";
  }
  return "bad_model";
}

// ---- reading: every accessor names the place it reads, and refuses what is not as written ----

class Reader {
 public:
  explicit Reader(const AnswerLimits& limits) : limits_(limits) {}

  const json& member(const json& o, const char* key, const std::string& where) const {
    if (!o.is_object()) invalid(where + " is not an object");
    auto it = o.find(key);
    if (it == o.end()) invalid(where + "." + key + " is missing");
    return *it;
  }
  std::string string(const json& v, const std::string& where) {
    if (!v.is_string()) invalid(where + " is not a string");
    const auto& s = v.get_ref<const std::string&>();
    if (s.size() > limits_.max_string_bytes) invalid(where + " is over " + std::to_string(limits_.max_string_bytes) + " bytes");
    if (++strings_ > limits_.max_strings) invalid("over " + std::to_string(limits_.max_strings) + " strings");
    return s;
  }
  std::vector<std::string> strings(const json& v, const std::string& where) {
    if (!v.is_array()) invalid(where + " is not an array");
    std::vector<std::string> out;
    for (size_t i = 0; i < v.size(); ++i) out.push_back(string(v[i], where + "[" + std::to_string(i) + "]"));
    return out;
  }
  bool boolean(const json& v, const std::string& where) const {
    if (!v.is_boolean()) invalid(where + " is not true or false");
    return v.get<bool>();
  }
  // An integer in [lo, hi].
  long long integer(const json& v, long long lo, long long hi, const std::string& where) const {
    if (!v.is_number_integer()) invalid(where + " is not an integer");
    if (v.is_number_unsigned() && v.get<unsigned long long>() > static_cast<unsigned long long>(hi))
      invalid(where + " is out of range");
    const long long x = v.get<long long>();
    if (x < lo || x > hi) invalid(where + " is " + std::to_string(x) + ", out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return x;
  }
  // A node index, or -1 when `none` allows it.
  int node(const json& v, int nodes, bool none, const std::string& where) const {
    return static_cast<int>(integer(v, none ? -1 : 0, nodes - 1, where));
  }
  float number(const json& v, const std::string& where) const {
    if (!v.is_number()) invalid(where + " is not a number");
    const double d = v.get<double>();
    if (!std::isfinite(d) || std::fabs(d) > std::numeric_limits<float>::max()) invalid(where + " is not finite");
    return static_cast<float>(d);
  }
  std::vector<float> numbers(const json& v, size_t count, const std::string& where) const {
    if (!v.is_array() || v.size() != count) invalid(where + " is not " + std::to_string(count) + " numbers");
    std::vector<float> out;
    for (size_t i = 0; i < count; ++i) out.push_back(number(v[i], where + "[" + std::to_string(i) + "]"));
    return out;
  }
  vec3 vec(const json& v, const std::string& where) const {
    auto f = numbers(v, 3, where);
    return vec3(f[0], f[1], f[2]);
  }
  quat rotation(const json& v, const std::string& where) const {
    auto f = numbers(v, 4, where);
    const quat q = quat_xyzw(f[0], f[1], f[2], f[3]);
    const float len = glm::length(q);
    if (!(len > 0.5f && len < 2.0f)) invalid(where + " is not a unit quaternion");
    return q / len;
  }
  mat4 matrix(const json& v, const std::string& where) const {
    auto f = numbers(v, 16, where);
    mat4 m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m[c][r] = f[c * 4 + r];
    return m;
  }
  const json& array(const json& v, size_t most, const std::string& where) const {
    if (!v.is_array()) invalid(where + " is not an array");
    if (v.size() > most) invalid(where + " has " + std::to_string(v.size()) + " entries, over " + std::to_string(most));
    return v;
  }

 private:
  const AnswerLimits& limits_;
  size_t strings_ = 0;
};

Skeleton read_skeleton(Reader& in, const json& j, const AnswerLimits& limits) {
  Skeleton sk;
  sk.source = in.string(in.member(j, "source", "skeleton"), "skeleton.source");
  sk.size_bytes = static_cast<size_t>(in.integer(in.member(j, "size_bytes", "skeleton"), 0, 1ll << 40, "skeleton.size_bytes"));
  const json& nodes = in.array(in.member(j, "nodes", "skeleton"), limits.max_nodes, "skeleton.nodes");
  const int n = static_cast<int>(nodes.size());
  sk.nodes.resize(n);
  for (int i = 0; i < n; ++i) {
    const json& src = nodes[i];
    const std::string where = "skeleton.nodes[" + std::to_string(i) + "]";
    auto& node = sk.nodes[i];
    node.name = in.string(in.member(src, "name", where), where + ".name");
    node.parent = in.node(in.member(src, "parent", where), n, true, where + ".parent");
    const json& children = in.array(in.member(src, "children", where), static_cast<size_t>(n), where + ".children");
    for (size_t c = 0; c < children.size(); ++c)
      node.children.push_back(in.node(children[c], n, false, where + ".children[" + std::to_string(c) + "]"));
    node.rest.translation = in.vec(in.member(src, "t", where), where + ".t");
    node.rest.rotation = in.rotation(in.member(src, "r", where), where + ".r");
    node.rest.scale = in.vec(in.member(src, "s", where), where + ".s");
    node.rest_local = in.matrix(in.member(src, "local", where), where + ".local");
    node.from_matrix = in.boolean(in.member(src, "from_matrix", where), where + ".from_matrix");
    node.is_joint = in.boolean(in.member(src, "joint", where), where + ".joint");
    node.mesh = static_cast<int>(in.integer(in.member(src, "mesh", where), -1, std::numeric_limits<int>::max(), where + ".mesh"));
    node.skin = static_cast<int>(in.integer(in.member(src, "skin", where), -1, std::numeric_limits<int>::max(), where + ".skin"));
    node.weighted = static_cast<int>(in.integer(in.member(src, "weighted", where), -1, 1, where + ".weighted"));
  }
  // Children and parents must tell the same tree: each child names its parent, and each node
  // with a parent is among that parent's children exactly once.
  std::vector<int> listed(n, 0);
  for (int i = 0; i < n; ++i)
    for (int c : sk.nodes[i].children) {
      if (sk.nodes[c].parent != i) invalid("skeleton.nodes[" + std::to_string(c) + "] is a child of nodes[" + std::to_string(i) + "] but names another parent");
      if (++listed[c] > 1) invalid("skeleton.nodes[" + std::to_string(c) + "] is listed as a child twice");
    }
  for (int i = 0; i < n; ++i)
    if (sk.nodes[i].parent >= 0 && listed[i] != 1)
      invalid("skeleton.nodes[" + std::to_string(i) + "] names a parent that does not list it");
  // Single parents, so a cycle is a loop of parent links: no chain is longer than n.
  for (int i = 0; i < n; ++i) {
    int steps = 0;
    for (int p = sk.nodes[i].parent; p >= 0; p = sk.nodes[p].parent)
      if (++steps > n) invalid("skeleton.nodes: a cycle through nodes[" + std::to_string(i) + "]");
  }
  const json& roots = in.array(in.member(j, "roots", "skeleton"), static_cast<size_t>(n), "skeleton.roots");
  for (size_t r = 0; r < roots.size(); ++r) sk.roots.push_back(in.node(roots[r], n, false, "skeleton.roots[" + std::to_string(r) + "]"));
  const json& skins = in.array(in.member(j, "skins", "skeleton"), static_cast<size_t>(n) + 1, "skeleton.skins");
  for (size_t s = 0; s < skins.size(); ++s) {
    const std::string where = "skeleton.skins[" + std::to_string(s) + "]";
    SkeletonSkin skin;
    skin.name = in.string(in.member(skins[s], "name", where), where + ".name");
    const json& joints = in.array(in.member(skins[s], "joints", where), static_cast<size_t>(n) * 4, where + ".joints");
    for (size_t k = 0; k < joints.size(); ++k) skin.joints.push_back(in.node(joints[k], n, false, where + ".joints[" + std::to_string(k) + "]"));
    const json& binds = in.array(in.member(skins[s], "inverse_binds", where), joints.size(), where + ".inverse_binds");
    if (!binds.empty() && binds.size() != joints.size()) invalid(where + ".inverse_binds is not one per joint");
    for (size_t k = 0; k < binds.size(); ++k) skin.inverse_binds.push_back(in.matrix(binds[k], where + ".inverse_binds[" + std::to_string(k) + "]"));
    skin.skeleton = in.node(in.member(skins[s], "skeleton", where), n, true, where + ".skeleton");
    sk.skins.push_back(std::move(skin));
  }
  for (int i = 0; i < n; ++i)
    if (sk.nodes[i].skin >= static_cast<int>(sk.skins.size()))
      invalid("skeleton.nodes[" + std::to_string(i) + "].skin names a skin that does not exist");
  const json& bounds = in.member(j, "bounds", "skeleton");
  sk.bounds.min = in.vec(in.member(bounds, "min", "skeleton.bounds"), "skeleton.bounds.min");
  sk.bounds.max = in.vec(in.member(bounds, "max", "skeleton.bounds"), "skeleton.bounds.max");
  sk.bounds.valid = in.boolean(in.member(bounds, "valid", "skeleton.bounds"), "skeleton.bounds.valid");
  if (sk.bounds.valid && glm::any(glm::lessThan(sk.bounds.max, sk.bounds.min))) invalid("skeleton.bounds: max is below min");
  sk.height = in.number(in.member(j, "height", "skeleton"), "skeleton.height");
  if (sk.height < 0.0f) invalid("skeleton.height is negative");
  sk.warnings = in.strings(in.member(j, "warnings", "skeleton"), "skeleton.warnings");
  if (auto v = j.find("vrm"); v != j.end()) {
    VrmHumanoid vrm;
    vrm.version = static_cast<int>(in.integer(in.member(*v, "version", "skeleton.vrm"), 0, 1, "skeleton.vrm.version"));
    const json& bones = in.member(*v, "bones", "skeleton.vrm");
    if (!bones.is_object() || bones.size() > 128) invalid("skeleton.vrm.bones is not a map of at most 128 bones");
    for (const auto& [bone, node] : bones.items()) {
      in.string(json(bone), "skeleton.vrm.bones key");
      vrm.bones[bone] = in.node(node, n, false, "skeleton.vrm.bones." + bone);
    }
    sk.vrm = std::move(vrm);
  }
  sk.update_world();  // rest_world and depth: ours, from the checked local transforms
  return sk;
}

HumanoidMap read_humanoid(Reader& in, const json& j, int nodes) {
  HumanoidMap m;
  m.humanoid = in.boolean(in.member(j, "humanoid", "humanoid"), "humanoid.humanoid");
  m.reason = in.string(in.member(j, "reason", "humanoid"), "humanoid.reason");
  m.strategy = in.string(in.member(j, "strategy", "humanoid"), "humanoid.strategy");
  const json& slots = in.member(j, "nodes", "humanoid");
  if (!slots.is_array() || slots.size() != kSlotCount) invalid("humanoid.nodes is not one node per slot");
  for (size_t i = 0; i < kSlotCount; ++i) m.nodes[i] = in.node(slots[i], nodes, true, "humanoid.nodes[" + std::to_string(i) + "]");
  // One node per slot: two slots on one bone would drive it twice per tick.
  std::vector<int> used;
  for (int node : m.nodes)
    if (node >= 0) used.push_back(node);
  std::sort(used.begin(), used.end());
  if (std::adjacent_find(used.begin(), used.end()) != used.end()) invalid("humanoid.nodes names one node for two slots");
  if (m.humanoid)
    for (size_t i = 0; i < kSlotCount; ++i)
      if (is_required(slot_at(i)) && m.nodes[i] < 0)
        invalid("humanoid: a humanoid without its " + std::string(slot_name(slot_at(i))));
  m.forward = in.vec(in.member(j, "forward", "humanoid"), "humanoid.forward");
  m.up = in.vec(in.member(j, "up", "humanoid"), "humanoid.up");
  for (const auto& [v, name] : {std::pair{m.forward, "forward"}, std::pair{m.up, "up"}})
    if (std::fabs(glm::length(v) - 1.0f) > 0.01f) invalid(std::string("humanoid.") + name + " is not a unit vector");
  m.names_mirrored = in.boolean(in.member(j, "names_mirrored", "humanoid"), "humanoid.names_mirrored");
  m.pose = in.string(in.member(j, "pose", "humanoid"), "humanoid.pose");
  m.size_bytes = static_cast<size_t>(in.integer(in.member(j, "size_bytes", "humanoid"), 0, 1ll << 40, "humanoid.size_bytes"));
  m.warnings = in.strings(in.member(j, "warnings", "humanoid"), "humanoid.warnings");
  const json& evidence = in.member(j, "evidence", "humanoid");
  if (!evidence.is_array() || evidence.size() != kSlotCount) invalid("humanoid.evidence is not one entry per slot");
  for (size_t i = 0; i < kSlotCount; ++i) {
    const std::string where = "humanoid.evidence[" + std::to_string(i) + "]";
    auto& e = m.evidence[i];
    e.confidence = in.number(in.member(evidence[i], "confidence", where), where + ".confidence");
    if (e.confidence < 0.0f || e.confidence > 1.0f) invalid(where + ".confidence is outside 0..1");
    e.chose = in.strings(in.member(evidence[i], "chose", where), where + ".chose");
    e.disagreed = in.strings(in.member(evidence[i], "disagreed", where), where + ".disagreed");
  }
  const json& sides = in.member(j, "sides", "humanoid");
  m.sides.confidence = in.number(in.member(sides, "confidence", "humanoid.sides"), "humanoid.sides.confidence");
  m.sides.arms = in.number(in.member(sides, "arms", "humanoid.sides"), "humanoid.sides.arms");
  m.sides.legs = in.number(in.member(sides, "legs", "humanoid.sides"), "humanoid.sides.legs");
  m.sides.facing_from = in.string(in.member(sides, "facing_from", "humanoid.sides"), "humanoid.sides.facing_from");
  m.sides.low_confidence = in.boolean(in.member(sides, "low_confidence", "humanoid.sides"), "humanoid.sides.low_confidence");
  const json& votes = in.array(in.member(sides, "votes", "humanoid.sides"), 64, "humanoid.sides.votes");
  for (size_t v = 0; v < votes.size(); ++v) {
    const std::string where = "humanoid.sides.votes[" + std::to_string(v) + "]";
    FacingVote vote;
    vote.cue = in.string(in.member(votes[v], "cue", where), where + ".cue");
    vote.weight = in.number(in.member(votes[v], "weight", where), where + ".weight");
    vote.agrees = in.boolean(in.member(votes[v], "agrees", where), where + ".agrees");
    m.sides.votes.push_back(std::move(vote));
  }
  m.not_found = in.strings(in.member(j, "not_found", "humanoid"), "humanoid.not_found");
  return m;
}

SandboxReport read_sandbox(Reader& in, const json& j) {
  SandboxReport s;
  s.memory_limit = in.boolean(in.member(j, "memory_limit", "sandbox"), "sandbox.memory_limit");
  s.cpu_limit = in.boolean(in.member(j, "cpu_limit", "sandbox"), "sandbox.cpu_limit");
  s.no_files = in.boolean(in.member(j, "no_files", "sandbox"), "sandbox.no_files");
  s.landlock = in.boolean(in.member(j, "landlock", "sandbox"), "sandbox.landlock");
  s.seccomp = in.boolean(in.member(j, "seccomp", "sandbox"), "sandbox.seccomp");
  s.note = in.string(in.member(j, "note", "sandbox"), "sandbox.note");
  return s;
}

size_t size_member(const json& o, const char* key, const std::string& where) {
  auto it = o.find(key);
  if (it == o.end() || !it->is_number_unsigned()) invalid(where + "." + key + " is not a byte count");
  return it->get<size_t>();
}

}  // namespace

std::vector<uint8_t> encode_request(const WorkerRequest& request) {
  json buffers = json::array();
  for (const auto& [uri, bytes] : request.buffers) buffers.push_back({{"uri", uri}, {"bytes", bytes.size()}});
  const json header = {{"op", request.op == WorkerRequest::Op::uris ? "uris" : "load"},
                       {"name", request.name},
                       {"bytes", request.bytes.size()},
                       {"buffers", buffers},
                       {"images", request.images},
                       {"limits",
                        {{"max_bytes", request.limits.max_bytes},
                         {"max_nodes", request.limits.max_nodes},
                         {"max_accessors", request.limits.max_accessors},
                         {"max_meshes", request.limits.max_meshes}}}};
  // Names come from file names and URIs: invalid UTF-8 is replaced, never a reason to throw.
  const std::string text = header.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
  std::vector<uint8_t> out(text.begin(), text.end());
  out.insert(out.end(), request.bytes.begin(), request.bytes.end());
  for (const auto& [uri, bytes] : request.buffers) out.insert(out.end(), bytes.begin(), bytes.end());
  return out;
}

std::optional<WorkerRequest> decode_request_header(std::string_view text, std::string& error) {
  try {
    if (protocol::json_depth(text, 8) > 4) invalid("the header nests too deep");
    const json header = json::parse(text, nullptr, false);
    if (!header.is_object()) invalid("the header is not a JSON object");
    WorkerRequest request;
    const auto op = header.value("op", std::string());
    if (op != "load" && op != "uris") invalid("unknown op '" + op + "'");
    request.op = op == "uris" ? WorkerRequest::Op::uris : WorkerRequest::Op::load;
    request.name = header.value("name", std::string("the file"));
    const json& limits = header.at("limits");
    request.limits.max_bytes = size_member(limits, "max_bytes", "limits");
    request.limits.max_nodes = size_member(limits, "max_nodes", "limits");
    request.limits.max_accessors = size_member(limits, "max_accessors", "limits");
    request.limits.max_meshes = size_member(limits, "max_meshes", "limits");
    // Every part within the file's limit: a header cannot make the reader allocate more.
    size_t total = 0;
    auto sized = [&](size_t n, const std::string& what) {
      total += n;
      if (n > request.limits.max_bytes || total > request.limits.max_bytes + (size_t{1} << 20))
        invalid(what + " is over the request's max_bytes");
      return n;
    };
    request.bytes.resize(sized(size_member(header, "bytes", "header"), "the file"));
    for (const auto& b : header.at("buffers")) {
      const std::string uri = b.at("uri").get<std::string>();
      request.buffers.emplace_back(uri, std::vector<uint8_t>(sized(size_member(b, "bytes", "buffer"), "buffer '" + uri + "'")));
    }
    for (const auto& i : header.at("images")) request.images.push_back(i.get<std::string>());
    return request;
  } catch (const std::exception& e) {
    error = e.what();
    return std::nullopt;
  }
}

std::optional<WorkerRequest> decode_request(std::span<const uint8_t> bytes, std::string& error) {
  const auto* begin = reinterpret_cast<const char*>(bytes.data());
  const auto* newline = static_cast<const char*>(std::memchr(begin, '\n', std::min<size_t>(bytes.size(), 1u << 20)));
  if (!newline) {
    error = "no header line";
    return std::nullopt;
  }
  auto request = decode_request_header(std::string_view(begin, static_cast<size_t>(newline - begin)), error);
  if (!request) return std::nullopt;
  size_t at = static_cast<size_t>(newline - begin) + 1;
  auto fill = [&](std::vector<uint8_t>& part) {
    if (part.size() > bytes.size() - at) return false;
    std::copy_n(bytes.begin() + static_cast<std::ptrdiff_t>(at), part.size(), part.begin());
    at += part.size();
    return true;
  };
  bool whole = fill(request->bytes);
  for (auto& [uri, part] : request->buffers) whole = whole && fill(part);
  if (!whole) {
    error = "the request is cut short";
    return std::nullopt;
  }
  if (at != bytes.size()) {
    error = "bytes after the last buffer";
    return std::nullopt;
  }
  return request;
}

std::string encode_answer(const WorkerAnswer& answer) {
  json j = {{"outcome", outcome_name(answer.outcome)},
            {"reason", answer.reason},
            {"sandbox",
             {{"memory_limit", answer.sandbox.memory_limit},
              {"cpu_limit", answer.sandbox.cpu_limit},
              {"no_files", answer.sandbox.no_files},
              {"landlock", answer.sandbox.landlock},
              {"seccomp", answer.sandbox.seccomp},
              {"note", answer.sandbox.note}}}};
  if (answer.outcome == WorkerAnswer::Outcome::loaded) {
    j["skeleton"] = skeleton_json(answer.skeleton);
    j["humanoid"] = humanoid_json(answer.humanoid);
  }
  if (answer.outcome == WorkerAnswer::Outcome::uris) {
    j["buffers"] = answer.buffers;
    j["images"] = answer.images;
  }
  // Names come from a stranger's file: invalid UTF-8 is replaced, never a reason to fail.
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::optional<WorkerAnswer> decode_answer(std::string_view text, const AnswerLimits& limits, std::string& error) {
  try {
    if (text.size() > limits.max_bytes) invalid("the answer is over " + std::to_string(limits.max_bytes) + " bytes");
    // The deepest answer is skeleton.skins[].inverse_binds[][] (5 levels); refuse deeper before
    // building anything, so no nesting reaches the parser's recursion.
    if (protocol::json_depth(text, 16) > 8) invalid("the answer nests too deep");
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) invalid("the answer is not a JSON object");
    Reader in(limits);
    WorkerAnswer answer;
    const std::string outcome = in.string(in.member(j, "outcome", "answer"), "outcome");
    if (outcome == "loaded") answer.outcome = WorkerAnswer::Outcome::loaded;
    else if (outcome == "bad_model") answer.outcome = WorkerAnswer::Outcome::bad_model;
    else if (outcome == "not_humanoid") answer.outcome = WorkerAnswer::Outcome::not_humanoid;
    else if (outcome == "uris") answer.outcome = WorkerAnswer::Outcome::uris;
    else invalid("unknown outcome '" + outcome + "'");
    answer.reason = in.string(in.member(j, "reason", "answer"), "reason");
    answer.sandbox = read_sandbox(in, in.member(j, "sandbox", "answer"));
    if (answer.outcome == WorkerAnswer::Outcome::loaded) {
      answer.skeleton = read_skeleton(in, in.member(j, "skeleton", "answer"), limits);
      answer.humanoid = read_humanoid(in, in.member(j, "humanoid", "answer"), static_cast<int>(answer.skeleton.nodes.size()));
      if (!answer.humanoid.humanoid) invalid("loaded, but the map is not a humanoid");
    } else if (answer.outcome == WorkerAnswer::Outcome::uris) {
      answer.buffers = in.strings(in.member(j, "buffers", "answer"), "buffers");
      answer.images = in.strings(in.member(j, "images", "answer"), "images");
    } else if (answer.reason.empty()) {
      invalid("a refusal without a reason");
    }
    return answer;
  } catch (const Invalid& e) {
    error = e.what();
  } catch (const std::exception& e) {  // nlohmann's type errors: a shape this file does not expect
    error = std::string("the answer is malformed: ") + e.what();
  }
  return std::nullopt;
}

}  // namespace embody::worker
