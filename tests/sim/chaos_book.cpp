#include "chaos_book.hpp"

namespace embody::sim::chaos {

namespace {
constexpr size_t kKeptFindings = 200;  // the report keeps the first ones; all are counted
}

std::string_view op_name(Op op) {
  static constexpr std::array<std::string_view, kOps> names = {
      "tcp_connect", "upgrade", "hello", "welcome", "pose", "snapshot", "snapshot_decoded", "text_in", "join",
      "set_avatar", "ping", "pong", "peer_event", "malformed", "bye", "close_frame", "fin", "rst", "half_upgrade",
      "half_frame", "stall", "stalled_closed", "rate_limited", "pose_rate", "policy_closed", "server_closed",
      "redirect", "episode", "voice", "voice_heard"};
  return names[static_cast<size_t>(op)];
}

Book::Book(const std::vector<ActorKind>& kinds, std::string node_url)
    : kinds_(kinds), node_url_(std::move(node_url)), records_(kinds.size()) {}

void Book::set_open(size_t actor, bool open, const std::string& url) {
  std::lock_guard lock(mutex_);
  auto& r = records_[actor];
  r.open = open;
  r.url = url;
  if (!open) {
    r.room.clear();
    r.snapshot_ids.clear();
    r.peers.clear();
  }
}

void Book::set_room(size_t actor, const std::string& room, uint32_t id) {
  std::lock_guard lock(mutex_);
  auto& r = records_[actor];
  r.room = room;
  r.id = id;
  r.snapshot_ids.clear();  // a snapshot of the room it was in says nothing about this one
  r.snapshot_at = {};
}

void Book::set_snapshot(size_t actor, std::vector<uint32_t> ids) {
  std::lock_guard lock(mutex_);
  records_[actor].snapshot_ids = std::move(ids);
  records_[actor].snapshot_at = Clock::now();
}

void Book::set_peers(size_t actor, std::set<uint32_t> peers) {
  std::lock_guard lock(mutex_);
  records_[actor].peers = std::move(peers);
}

void Book::set_quiescent(size_t actor, bool quiescent) {
  std::lock_guard lock(mutex_);
  records_[actor].quiescent = quiescent;
}

void Book::set_done(size_t actor) {
  std::lock_guard lock(mutex_);
  records_[actor].done = true;
}

void Book::touch_room(const std::string& room) {
  const double t = now_s();
  std::lock_guard lock(mutex_);
  touched_[room] = t;
}

void Book::finding(const std::string& kind, const std::string& description) {
  const double t = now_s();
  std::lock_guard lock(mutex_);
  ++finding_count_;
  if (findings_.size() < kKeptFindings) findings_.push_back({kind, description, t});
}

Truth Book::truth() const {
  Truth t;
  const auto now = Clock::now();
  std::lock_guard lock(mutex_);
  for (size_t i = 0; i < records_.size(); ++i) {
    const auto& r = records_[i];
    if (!r.open || r.url != node_url_) continue;
    ++t.connections;
    if (r.room.empty()) continue;
    ++t.users;
    t.members[r.room].insert(r.id);
    const ActorKind k = kinds_[i];
    if (k != ActorKind::well_behaved && k != ActorKind::room_changer) continue;
    ObserverView v{i, r.room, r.id, r.snapshot_ids, r.peers, 1e9};
    if (r.snapshot_at != Clock::time_point{}) v.snapshot_age_s = std::chrono::duration<double>(now - r.snapshot_at).count();
    t.observers.push_back(std::move(v));
  }
  return t;
}

bool Book::all_quiescent() const {
  std::lock_guard lock(mutex_);
  for (const auto& r : records_)
    if (!r.done && !r.quiescent) return false;
  return true;
}

bool Book::all_done() const {
  std::lock_guard lock(mutex_);
  for (const auto& r : records_)
    if (!r.done) return false;
  return true;
}

std::vector<std::string> Book::unsettled() const {
  std::vector<std::string> out;
  std::lock_guard lock(mutex_);
  for (size_t i = 0; i < records_.size(); ++i)
    if (!records_[i].done && !records_[i].quiescent)
      out.push_back("actor " + std::to_string(i) + " (" + std::string(kind_name(kinds_[i])) + ")");
  return out;
}

std::map<std::string, double> Book::last_touched() const {
  std::lock_guard lock(mutex_);
  return touched_;
}

std::vector<Finding> Book::findings() const {
  std::lock_guard lock(mutex_);
  return findings_;
}

uint64_t Book::finding_count() const {
  std::lock_guard lock(mutex_);
  return finding_count_;
}

std::array<uint64_t, kOps> Book::ops() const {
  std::array<uint64_t, kOps> out{};
  for (size_t i = 0; i < kOps; ++i) out[i] = ops_[i].load();
  return out;
}

}  // namespace embody::sim::chaos
