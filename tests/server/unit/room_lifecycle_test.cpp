// A room and its manager on a real io_context (two threads), with recording members standing in
// for sessions (the session is not what these tests test; it has its own tests through sockets).
#include "rooms/room.hpp"

#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "avatars/avatar_registry.hpp"
#include "app/metrics.hpp"
#include "rooms/room_manager.hpp"
#include "test_paths.hpp"

namespace embody::server {
namespace {

using namespace std::chrono_literals;
namespace net = boost::asio;

const AvatarRegistry& avatars() {
  static std::unique_ptr<AvatarRegistry> registry = AvatarRegistry::load(test::source_dir() / "assets" / "avatars", 20u << 20);
  return *registry;
}

// Records what a room tells it. Thread-safe: the room calls it from its strand.
class RecordingMember : public RoomMember {
 public:
  explicit RecordingMember(bool alive = true) : alive_(alive) {}
  bool alive() const override { return alive_.load(); }
  void post_text(uint64_t, std::shared_ptr<const std::string> text) override { push("text " + *text); }
  void offer_snapshot(SnapshotRef snapshot) override {
    std::lock_guard lock(mutex_);
    ++snapshots_;
    last_snapshot_size_ = snapshot.size();
    cv_.notify_all();
  }
  void post_joined(std::shared_ptr<Room> room, uint64_t ticket, std::string) override {
    std::lock_guard lock(mutex_);
    room_ = std::move(room);
    events_.push_back("joined " + std::to_string(ticket));
    cv_.notify_all();
  }
  void post_join_refused(uint64_t ticket, protocol::Error error) override {
    push("refused " + std::to_string(ticket) + " " + std::string(protocol::wire_code(error.code)));
  }
  void post_redirect(uint64_t, std::string url) override { push("redirect " + url); }

  // Waits until an event starting with `prefix` was recorded.
  bool wait_for(const std::string& prefix, std::chrono::milliseconds timeout = 2s) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] {
      for (const auto& e : events_)
        if (e.rfind(prefix, 0) == 0) return true;
      return false;
    });
  }
  bool wait_snapshots(size_t n, std::chrono::milliseconds timeout = 2s) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return snapshots_ >= n; });
  }
  std::vector<std::string> events() {
    std::lock_guard lock(mutex_);
    return events_;
  }
  size_t snapshots() {
    std::lock_guard lock(mutex_);
    return snapshots_;
  }
  std::shared_ptr<Room> room() {
    std::lock_guard lock(mutex_);
    return room_;
  }

 private:
  void push(std::string e) {
    std::lock_guard lock(mutex_);
    events_.push_back(std::move(e));
    cv_.notify_all();
  }
  std::atomic<bool> alive_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::string> events_;
  size_t snapshots_ = 0;
  size_t last_snapshot_size_ = 0;
  std::shared_ptr<Room> room_;  // as a session holds its room
};

std::shared_ptr<User> make_user(uint32_t id) {
  auto u = std::make_shared<User>();
  u->id = id;
  u->name = "u" + std::to_string(id);
  u->avatar.store(avatars().list().front());
  return u;
}

class RoomLifecycle : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_GT(avatars().size(), 0u);
    for (int i = 0; i < 2; ++i) threads_.emplace_back([this] { ioc_.run(); });
  }
  void TearDown() override {
    work_.reset();
    // Rooms re-arm their tick while they have members: stop the context, then let go of them.
    ioc_.stop();
    for (auto& t : threads_) t.join();
    rooms_.drop_all_after_stop();
  }
  // Polls `pred` on this thread until it holds.
  static bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 2s) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      if (pred()) return true;
      std::this_thread::sleep_for(5ms);
    }
    return pred();
  }

  net::io_context ioc_{2};
  net::executor_work_guard<net::io_context::executor_type> work_ = net::make_work_guard(ioc_);
  Metrics metrics_;
  std::vector<std::string> dropped_;
  std::mutex dropped_mutex_;
  RoomManager rooms_{ioc_, metrics_, RoomSettings{72.0, 2}, 2, [this](const std::string& name) {
                       std::lock_guard lock(dropped_mutex_);
                       dropped_.push_back(name);
                     }};
  std::vector<std::thread> threads_;
};

TEST_F(RoomLifecycle, JoinTickLeaveAndTheEmptyRoomIsDropped) {
  auto a = std::make_shared<RecordingMember>(), b = std::make_shared<RecordingMember>();
  auto room = rooms_.get_or_create("r");
  ASSERT_TRUE(room);
  room->request_join(a, make_user(1), 11);
  ASSERT_TRUE(a->wait_for("joined 11"));
  EXPECT_EQ(metrics_.users.load(), 1) << "told after it was added";
  rooms_.get_or_create("r")->request_join(b, make_user(2), 12);
  ASSERT_TRUE(b->wait_for("joined 12"));
  ASSERT_TRUE(a->wait_for("text {\"type\":\"peer_joined\""));
  // Both get the same tick's snapshot, once per tick.
  ASSERT_TRUE(a->wait_snapshots(5));
  ASSERT_TRUE(b->wait_snapshots(5));
  room->leave(2);
  ASSERT_TRUE(a->wait_for("text {\"type\":\"peer_left\",\"id\":2}"));
  room->leave(1);
  EXPECT_TRUE(eventually([&] { return rooms_.size() == 0; })) << "the empty room is dropped";
  EXPECT_EQ(metrics_.users.load(), 0);
  EXPECT_EQ(metrics_.rooms.load(), 0);
  std::lock_guard lock(dropped_mutex_);
  EXPECT_EQ(dropped_, std::vector<std::string>{"r"}) << "its cluster lease is released";
}

// Issue 13, trigger 3: a session that closed before its join reached the room must not become a
// member (a ghost that nobody ever removes).
TEST_F(RoomLifecycle, AClosedSessionIsNeverAdded) {
  auto gone = std::make_shared<RecordingMember>(/*alive=*/false);
  rooms_.get_or_create("ghost")->request_join(gone, make_user(1), 1);
  EXPECT_TRUE(eventually([&] { return rooms_.size() == 0; })) << "the room that only a ghost asked for is dropped";
  EXPECT_EQ(metrics_.users.load(), 0);
  EXPECT_TRUE(gone->events().empty()) << "a closed session is told nothing";
}

// A join followed by its leave (the session closed meanwhile) leaves nothing behind, however the
// two are interleaved with other members' joins.
TEST_F(RoomLifecycle, EveryJoinsLeaveRemovesItEvenWhenItArrivesRightAfter) {
  auto stay = std::make_shared<RecordingMember>();
  rooms_.get_or_create("r")->request_join(stay, make_user(100), 1);
  ASSERT_TRUE(stay->wait_for("joined 1"));
  for (uint32_t i = 1; i <= 50; ++i) {
    auto m = std::make_shared<RecordingMember>();
    auto room = rooms_.get_or_create("r");
    room->request_join(m, make_user(i), i);
    room->leave(i);  // posted after the join: the room sees both, in order
  }
  EXPECT_TRUE(eventually([&] { return metrics_.users.load() == 1; }));
  EXPECT_EQ(rooms_.size(), 1u);
}

TEST_F(RoomLifecycle, AFullRoomRefusesAndReleasesItsClaim) {
  std::vector<std::shared_ptr<RecordingMember>> m;
  for (uint32_t i = 1; i <= 3; ++i) {
    m.push_back(std::make_shared<RecordingMember>());
    rooms_.get_or_create("r")->request_join(m.back(), make_user(i), i);
  }
  ASSERT_TRUE(m[0]->wait_for("joined 1"));
  ASSERT_TRUE(m[1]->wait_for("joined 2"));
  ASSERT_TRUE(m[2]->wait_for("refused 3 room_full"));
  EXPECT_EQ(metrics_.users.load(), 2);
  auto room = m[0]->room();
  for (auto& member : m) member.reset();  // sessions gone; the room's members still hold theirs
  room->leave(1);
  room->leave(2);
  room->leave(3);  // the refused one's leave: a no-op
  room.reset();
  EXPECT_TRUE(eventually([&] { return rooms_.size() == 0; })) << "the refusal gave its claim back";
  EXPECT_EQ(metrics_.users.load(), 0);
}

TEST_F(RoomLifecycle, AFencedRoomSendsItsMembersAndLaterJoinsToTheNewOwner) {
  auto a = std::make_shared<RecordingMember>();
  auto room = rooms_.get_or_create("r");
  room->request_join(a, make_user(1), 1);
  ASSERT_TRUE(a->wait_for("joined 1"));
  EXPECT_TRUE(rooms_.fence("r", "ws://other:1/ws"));
  ASSERT_TRUE(a->wait_for("redirect ws://other:1/ws"));
  EXPECT_FALSE(rooms_.hosts("r")) << "new joins look the room up again";
  EXPECT_FALSE(rooms_.fence("r", "ws://other:1/ws"));
  // A join that was already on its way to the fenced room is redirected too.
  auto late = std::make_shared<RecordingMember>();
  room->claims.fetch_add(1);  // as get_or_create did for it before the fence
  room->request_join(late, make_user(2), 2);
  ASSERT_TRUE(late->wait_for("redirect ws://other:1/ws"));
  room->leave(1);
  EXPECT_TRUE(eventually([&] { return metrics_.users.load() == 0; }));
}

// Issue 13, trigger 1: a member that reacts to a broadcast by leaving (as a stalled session did,
// inline, inside the room's loop) cannot break the room's iteration: members only post.
TEST_F(RoomLifecycle, MembersLeavingDuringBroadcastsDoNotBreakTheRoom) {
  struct LeavingMember final : RecordingMember {
    std::shared_ptr<Room> room;
    uint32_t id = 0;
    std::atomic<bool> left{false};
    void post_text(uint64_t from, std::shared_ptr<const std::string> text) override {
      RecordingMember::post_text(from, std::move(text));
      if (room && !left.exchange(true)) room->leave(id);
    }
  };
  RoomManager big(ioc_, metrics_, RoomSettings{72.0, 64}, 4);
  constexpr uint32_t kMembers = 40;
  std::shared_ptr<Room> room;
  for (uint32_t i = 0; i < kMembers; ++i) room = big.get_or_create("r");  // one claim per join, as sessions take them
  std::vector<std::shared_ptr<LeavingMember>> members;
  for (uint32_t i = 1; i <= kMembers; ++i) {
    auto m = std::make_shared<LeavingMember>();
    m->room = room;
    m->id = i;
    members.push_back(m);
    room->request_join(m, make_user(i), i);
  }
  // Every peer_joined and peer_left makes its recipients leave: the room's count must follow
  // exactly, whatever order it happened in.
  auto stayed = [&] {
    int64_t n = 0;
    for (auto& m : members) n += m->left ? 0 : 1;
    return n;
  };
  EXPECT_TRUE(eventually([&] { return metrics_.users.load() == stayed() && stayed() <= 1; }, 5s))
      << metrics_.users.load() << " users, " << stayed() << " stayed";
  // And the room still works for a well-behaved member.
  auto fresh = std::make_shared<RecordingMember>();
  big.get_or_create("r")->request_join(fresh, make_user(999), 999);
  ASSERT_TRUE(fresh->wait_for("joined 999"));
  EXPECT_TRUE(fresh->wait_snapshots(3));
  for (auto& m : members) m->room.reset();
  work_.reset();
  ioc_.stop();
  for (auto& t : threads_) t.join();
  threads_.clear();
  big.drop_all_after_stop();
}

}  // namespace
}  // namespace embody::server
