#include <embody/eval/bvh.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace embody {

namespace {

constexpr size_t kMaxJoints = 4096;
constexpr size_t kMaxValues = size_t(1) << 28;  // about 1 GB of floats: refuse beyond

struct Token {
  std::string_view text;
  int line = 0;
};

// Splits into whitespace-separated tokens, remembering each one's line; '{' and '}' are tokens
// of their own even when glued to a word.
class Lexer {
 public:
  explicit Lexer(std::string_view s) : s_(s) {}

  bool next(Token& t) {
    skip_space();
    if (pos_ >= s_.size()) return false;
    t.line = line_;
    size_t start = pos_;
    if (s_[pos_] == '{' || s_[pos_] == '}') {
      t.text = s_.substr(pos_++, 1);
      return true;
    }
    while (pos_ < s_.size() && !is_space(s_[pos_]) && s_[pos_] != '{' && s_[pos_] != '}') ++pos_;
    t.text = s_.substr(start, pos_ - start);
    return true;
  }
  int line() const { return line_; }
  // Moves to the start of the next line and returns it (without its line end).
  bool next_line(std::string_view& out, int& line) {
    if (pos_ >= s_.size()) return false;
    size_t end = s_.find('\n', pos_);
    if (end == std::string_view::npos) end = s_.size();
    out = s_.substr(pos_, end - pos_);
    line = line_;
    pos_ = end < s_.size() ? end + 1 : end;
    ++line_;
    return true;
  }
  void skip_rest_of_line() {
    while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
    if (pos_ < s_.size()) {
      ++pos_;
      ++line_;
    }
  }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
  void skip_space() {
    while (pos_ < s_.size() && is_space(s_[pos_])) {
      if (s_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  std::string_view s_;
  size_t pos_ = 0;
  int line_ = 1;
};

bool parse_float(std::string_view t, float& v) {
  if (t.empty()) return false;
  const char* b = t.data();
  const char* e = t.data() + t.size();
  if (*b == '+') ++b;
  auto r = std::from_chars(b, e, v);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(v);
}

bool parse_count(std::string_view t, long& v) {
  auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && v >= 0;
}

bool channel_from(std::string_view t, BvhChannel& c) {
  // Case-insensitive on the first letter's axis; the rest as written by every exporter seen.
  if (t.size() < 9) return false;
  char axis = t[0] | 0x20;
  std::string rest;
  for (char ch : t.substr(1)) rest.push_back(static_cast<char>(ch | 0x20));
  int base;
  if (rest == "position") base = 0;
  else if (rest == "rotation") base = 3;
  else return false;
  if (axis < 'x' || axis > 'z') return false;
  c = static_cast<BvhChannel>(base + (axis - 'x'));
  return true;
}

std::string at(int line, const std::string& what) { return "line " + std::to_string(line) + ": " + what; }

quat axis_rotation(int axis, float degrees) {
  float h = glm::radians(degrees) * 0.5f;
  float s = std::sin(h), c = std::cos(h);
  if (axis == 0) return quat(c, s, 0, 0);
  if (axis == 1) return quat(c, 0, s, 0);
  return quat(c, 0, 0, s);
}

// "Frame\tTime:  0.0083" -> "Frame Time: 0.0083": runs of blanks count as one space ("Frame\tTime:"
// is seen in the wild), none at the ends.
std::string collapse_blanks(std::string_view line) {
  std::string collapsed;
  for (char ch : line) {
    bool blank = ch == ' ' || ch == '\t' || ch == '\r';
    if (blank) {
      if (!collapsed.empty() && collapsed.back() != ' ') collapsed.push_back(' ');
    } else {
      collapsed.push_back(ch);
    }
  }
  while (!collapsed.empty() && collapsed.back() == ' ') collapsed.pop_back();
  return collapsed;
}

// Whether `s` starts with `key`; `v` is then the rest, leading blanks dropped.
bool value_after(std::string_view s, std::string_view key, std::string_view& v) {
  if (s.substr(0, key.size()) != key) return false;
  v = s.substr(key.size());
  while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.remove_prefix(1);
  return true;
}

// One pass over the text: the HIERARCHY (joints, offsets, channels), the MOTION header, the
// frames. Every step returns false after fail() has named the line and what is wrong there.
class BvhParser {
 public:
  BvhParser(std::string_view text, float units) : lex_(text) { clip_.units = units; }

  bool parse() {
    if (!read_hierarchy() || !read_motion_header() || !read_frames()) return false;
    positions_to_metres();
    return true;
  }
  const std::string& error() const { return error_; }
  BvhClip take_clip() { return std::move(clip_); }

 private:
  bool fail(int line, const std::string& what) {
    error_ = at(line, what);
    return false;
  }
  const std::string& open_name() const { return clip_.joints[stack_.back()].name; }
  const std::string& pending_name() const { return clip_.joints[pending_].name; }

  // 1. HIERARCHY: a stack of open joints, each token handled by the step it starts.
  bool read_hierarchy() {
    Token t;
    if (!lex_.next(t)) return fail(1, "empty file (expected HIERARCHY)");
    if (t.text != "HIERARCHY") return fail(t.line, "expected HIERARCHY, found '" + std::string(t.text) + "'");
    while (true) {
      if (!lex_.next(t)) return fail(lex_.line(), "file ends inside HIERARCHY (missing MOTION)");
      if (t.text == "MOTION") return end_hierarchy(t);
      if (!hierarchy_token(t)) return false;
    }
  }

  bool hierarchy_token(const Token& t) {
    if (t.text == "ROOT" || t.text == "JOINT" || t.text == "End") return declare_joint(t);
    if (t.text == "{") {
      if (pending_ < 0) return fail(t.line, "unexpected '{'");
      stack_.push_back(pending_);
      pending_ = -1;
      return true;
    }
    if (t.text == "}") {
      if (stack_.empty()) return fail(t.line, "unexpected '}'");
      stack_.pop_back();
      return true;
    }
    if (t.text != "OFFSET" && t.text != "CHANNELS") return fail(t.line, "unexpected '" + std::string(t.text) + "' in HIERARCHY");
    if (pending_ >= 0) return fail(t.line, "expected '{' after joint '" + pending_name() + "'");
    if (stack_.empty()) return fail(t.line, std::string(t.text) + " outside a joint");
    return t.text == "OFFSET" ? read_offset(t) : read_channels(t);
  }

  // ROOT name, JOINT name or End Site: a new joint under the open one, its '{' still to come.
  bool declare_joint(const Token& t) {
    if (pending_ >= 0) return fail(t.line, "expected '{' after joint '" + pending_name() + "'");
    const bool end = t.text == "End";
    if (t.text == "ROOT") {
      if (seen_root_) return fail(t.line, "a second ROOT (only one skeleton per file is read)");
      if (!stack_.empty()) return fail(t.line, "ROOT inside another joint");
      seen_root_ = true;
    } else if (stack_.empty()) {
      return fail(t.line, std::string(t.text) + " outside ROOT");
    }
    if (!stack_.empty() && clip_.joints[stack_.back()].end_site) return fail(t.line, "End Site cannot have children");
    Token name;
    if (!lex_.next(name) || name.text == "{" || name.text == "}")
      return fail(t.line, end ? "expected 'Site' after End" : "joint without a name");
    if (end && name.text != "Site") return fail(name.line, "expected 'Site' after End");
    if (clip_.joints.size() >= kMaxJoints) return fail(t.line, "more than 4096 joints");
    BvhJoint j;
    j.parent = stack_.empty() ? -1 : stack_.back();
    j.end_site = end;
    j.line = t.line;
    j.name = end ? clip_.joints[j.parent].name + "_End" : std::string(name.text);
    clip_.joints.push_back(std::move(j));
    pending_ = static_cast<int>(clip_.joints.size()) - 1;
    return true;
  }

  bool read_offset(const Token& t) {
    vec3 o;
    for (int k = 0; k < 3; ++k) {
      Token v;
      if (!lex_.next(v) || !parse_float(v.text, o[k])) return fail(t.line, "OFFSET of '" + open_name() + "' needs three numbers");
    }
    clip_.joints[stack_.back()].offset = o * clip_.units;
    return true;
  }

  // CHANNELS n name...: the open joint's values within a frame, in the order listed.
  bool read_channels(const Token& t) {
    BvhJoint& j = clip_.joints[stack_.back()];
    if (j.end_site) return fail(t.line, "End Site cannot have CHANNELS");
    if (!j.channels.empty()) return fail(t.line, "second CHANNELS for '" + j.name + "'");
    Token n;
    long count = 0;
    if (!lex_.next(n) || !parse_count(n.text, count) || count > 6) return fail(t.line, "CHANNELS needs a count from 0 to 6");
    for (long k = 0; k < count; ++k) {
      Token c;
      BvhChannel ch;
      if (!lex_.next(c) || !channel_from(c.text, ch))
        return fail(c.line ? c.line : t.line, "unknown channel '" + std::string(c.text) + "' for '" + j.name + "'");
      for (BvhChannel prev : j.channels)
        if (prev == ch) return fail(c.line, "channel '" + std::string(c.text) + "' twice for '" + j.name + "'");
      j.channels.push_back(ch);
    }
    j.first_channel = clip_.channel_count;
    clip_.channel_count += j.channels.size();
    return true;
  }

  bool end_hierarchy(const Token& t) {
    if (!seen_root_) return fail(t.line, "MOTION before any ROOT");
    if (pending_ >= 0 || !stack_.empty())
      return fail(t.line, "MOTION inside joint '" + (stack_.empty() ? pending_name() : open_name()) + "' (missing '}')");
    if (clip_.joints.empty()) return fail(t.line, "no joints");
    return true;
  }

  // 2. MOTION header: "Frames: N" and "Frame Time: s" (either order, blank lines between).
  bool read_motion_header() {
    lex_.skip_rest_of_line();
    float frame_time = 0.0f;
    std::string_view line;
    while (frames_ < 0 || frame_time <= 0.0f) {
      if (!lex_.next_line(line, line_no_)) return fail(lex_.line(), "file ends before 'Frames:' and 'Frame Time:'");
      const std::string s = collapse_blanks(line);
      if (s.empty()) continue;
      std::string_view v;
      if (value_after(s, "Frames:", v)) {
        if (!parse_count(v, frames_)) return fail(line_no_, "'Frames:' needs a whole number");
      } else if (value_after(s, "Frame Time:", v)) {
        if (!parse_float(v, frame_time) || frame_time <= 0.0f || frame_time > 10.0f)
          return fail(line_no_, "'Frame Time:' needs a positive number of seconds");
      } else {
        return fail(line_no_, "expected 'Frames:' and 'Frame Time:' after MOTION");
      }
    }
    if (clip_.channel_count > 0 && static_cast<size_t>(frames_) > kMaxValues / clip_.channel_count)
      return fail(line_no_, "too many frames");
    clip_.frame_time = frame_time;
    return true;
  }

  // 3. Frames: one line each, channel_count numbers; blank lines between them are skipped (when
  //    there are channels to read).
  bool read_frames() {
    const size_t frames = static_cast<size_t>(frames_);
    clip_.values.reserve(frames * clip_.channel_count);
    size_t done = 0;
    std::string_view line;
    while (done < frames) {
      if (!lex_.next_line(line, line_no_))
        return fail(line_no_ + 1, "file ends after " + std::to_string(done) + " of " + std::to_string(frames_) + " frames");
      size_t n = 0;
      if (!read_frame_values(line, done, n)) return false;
      if (n == 0 && clip_.channel_count > 0) continue;
      if (n != clip_.channel_count)
        return fail(line_no_, "frame " + std::to_string(done) + " has " + std::to_string(n) + " values, expected " +
                                  std::to_string(clip_.channel_count));
      ++done;
    }
    clip_.frame_count = done;
    return true;
  }

  // The numbers on one frame line, appended to the values; `n` is how many (0: a blank line).
  bool read_frame_values(std::string_view line, size_t frame, size_t& n) {
    auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
    size_t p = 0;
    while (p < line.size()) {
      while (p < line.size() && blank(line[p])) ++p;
      if (p >= line.size()) break;
      size_t q = p;
      while (q < line.size() && !blank(line[q])) ++q;
      float v;
      if (!parse_float(line.substr(p, q - p), v))
        return fail(line_no_, "frame " + std::to_string(frame) + ": '" + std::string(line.substr(p, std::min<size_t>(q - p, 32))) +
                                  "' is not a finite number");
      if (n >= clip_.channel_count)
        return fail(line_no_, "frame " + std::to_string(frame) + " has more than " + std::to_string(clip_.channel_count) + " values");
      clip_.values.push_back(v);
      ++n;
      p = q;
    }
    return true;
  }

  // 4. Position channels to metres, once (rotations are degrees and stay so).
  void positions_to_metres() {
    for (const auto& j : clip_.joints)
      for (size_t k = 0; k < j.channels.size(); ++k)
        if (static_cast<int>(j.channels[k]) < 3)
          for (size_t f = 0; f < clip_.frame_count; ++f) clip_.values[f * clip_.channel_count + j.first_channel + k] *= clip_.units;
  }

  Lexer lex_;
  BvhClip clip_;
  std::string error_;
  std::vector<int> stack_;   // open joints, innermost last
  bool seen_root_ = false;
  int pending_ = -1;         // joint declared, its '{' not yet read
  long frames_ = -1;         // as the header says
  int line_no_ = 0;          // the last line read whole (MOTION header and frames)
};

}  // namespace

BvhResult parse_bvh(std::string_view text, float units) {
  BvhResult result;
  if (!(units > 0.0f) || !std::isfinite(units)) {
    result.error = "units must be a positive number of metres per file unit";
    return result;
  }
  BvhParser parser(text, units);
  if (parser.parse()) result.clip = parser.take_clip();
  else result.error = parser.error();
  return result;
}

BvhResult load_bvh(const std::string& path, float units) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    BvhResult r;
    r.error = "cannot open " + path;
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  BvhResult r = parse_bvh(ss.str(), units);
  if (!r.clip) r.error = path + ": " + r.error;
  return r;
}

Skeleton BvhClip::skeleton() const {
  Skeleton s;
  s.nodes.resize(joints.size());
  for (size_t i = 0; i < joints.size(); ++i) {
    auto& n = s.nodes[i];
    n.name = joints[i].name;
    n.parent = joints[i].parent;
    n.rest.translation = joints[i].offset;
    n.rest_local = n.rest.matrix();
    n.is_joint = !joints[i].end_site;
    if (n.parent >= 0) s.nodes[n.parent].children.push_back(static_cast<int>(i));
    else s.roots.push_back(static_cast<int>(i));
  }
  s.update_world();
  for (const auto& n : s.nodes) s.bounds.add(n.world_position());
  s.height = s.bounds.size().y;
  return s;
}

void BvhClip::local_pose(size_t frame, std::vector<Transform>& out) const {
  out.resize(joints.size());
  const float* v = values.data() + frame * channel_count;
  for (size_t i = 0; i < joints.size(); ++i) {
    const BvhJoint& j = joints[i];
    Transform t;
    t.translation = j.offset;
    quat r(1, 0, 0, 0);
    for (size_t k = 0; k < j.channels.size(); ++k) {
      int c = static_cast<int>(j.channels[k]);
      float x = v[j.first_channel + k];
      if (c < 3) t.translation[c] += x;
      else r = r * axis_rotation(c - 3, x);  // listed order: R = R1 * R2 * R3
    }
    t.rotation = glm::normalize(r);
    out[i] = t;
  }
}

void BvhClip::world_pose(size_t frame, std::vector<vec3>& positions, std::vector<quat>& rotations) const {
  std::vector<Transform> local;
  local_pose(frame, local);
  positions.resize(joints.size());
  rotations.resize(joints.size());
  for (size_t i = 0; i < joints.size(); ++i) {
    int p = joints[i].parent;
    if (p < 0) {
      positions[i] = local[i].translation;
      rotations[i] = local[i].rotation;
    } else {
      positions[i] = positions[p] + rotations[p] * local[i].translation;
      rotations[i] = glm::normalize(rotations[p] * local[i].rotation);
    }
  }
}

void BvhClip::world_positions(size_t frame, std::vector<vec3>& positions) const {
  std::vector<quat> r;
  world_pose(frame, positions, r);
}

}  // namespace embody
