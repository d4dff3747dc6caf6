// Unit tests of the chaos mode's pure parts: the seeded schedule, the options, the invariant
// comparisons, the ledger's truth, the raw frame builder.
#include <gtest/gtest.h>

#include <map>

#include "chaos_book.hpp"
#include "chaos_invariants.hpp"
#include "chaos_link.hpp"
#include "chaos_options.hpp"
#include "chaos_probe.hpp"
#include "chaos_schedule.hpp"

namespace embody::sim::chaos {
namespace {

TEST(ChaosRng, OneSeedOneSchedule) {
  auto a = ChaosRng::for_actor(42, 3), b = ChaosRng::for_actor(42, 3);
  auto other_actor = ChaosRng::for_actor(42, 4), other_seed = ChaosRng::for_actor(43, 3);
  int same_actor = 0, same_seed = 0;
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.next();
    EXPECT_EQ(x, b.next());
    same_actor += x == other_actor.next();
    same_seed += x == other_seed.next();
  }
  EXPECT_EQ(same_actor, 0);
  EXPECT_EQ(same_seed, 0);
  // splitmix64's published first output for seed 0 (platform independent).
  EXPECT_EQ(ChaosRng(0).next(), 0xe220a8397b1dcdafull);
}

TEST(ChaosRng, RangesAndWeights) {
  ChaosRng r(7);
  std::array<int, 3> hits{};
  const double weights[3] = {1, 0, 3};
  for (int i = 0; i < 4000; ++i) {
    EXPECT_LT(r.below(5), 5u);
    const double u = r.uniform(1.5, 2.5);
    EXPECT_GE(u, 1.5);
    EXPECT_LT(u, 2.5);
    ++hits[r.weighted(weights, 3)];
  }
  EXPECT_EQ(hits[1], 0);  // a zero weight is never drawn
  EXPECT_NEAR(hits[2] / 4000.0, 0.75, 0.05);
  EXPECT_EQ(r.below(1), 0u);
}

TEST(ChaosSchedule, TheMixHasObserversFirstAndEveryKind) {
  const auto kinds = assign_kinds(24, {});
  EXPECT_EQ(kinds[0], ActorKind::well_behaved);
  std::map<ActorKind, int> n;
  for (auto k : kinds) ++n[k];
  EXPECT_EQ(n.size(), kActorKinds);
  EXPECT_EQ(n[ActorKind::well_behaved], 6);
  EXPECT_EQ(n[ActorKind::staller], 4);
  EXPECT_EQ(n[ActorKind::abrupt], 4);
  const auto only = assign_kinds(5, {ActorKind::well_behaved});
  for (auto k : only) EXPECT_EQ(k, ActorKind::well_behaved);
  for (size_t i = 0; i < kActorKinds; ++i)
    EXPECT_EQ(kind_from_name(kind_name(static_cast<ActorKind>(i))), static_cast<ActorKind>(i));
  EXPECT_FALSE(kind_from_name("nobody"));
}

TEST(ChaosSchedule, RoomsAndChoices) {
  EXPECT_EQ(room_name(0, 3), "chaos-0");
  EXPECT_EQ(room_name(3, 3), "chaos-t0");
  ChaosRng r(1);
  std::array<int, kAbruptStyles> styles{};
  for (int i = 0; i < 2000; ++i) {
    const size_t current = r.below(3 + kTransientRooms);
    const size_t next = pick_other_room(r, current, 3);
    EXPECT_NE(next, current);  // a join to the room one is in is refused (already_joined)
    EXPECT_LT(next, 3 + kTransientRooms);
    EXPECT_LT(pick_room(r, 3, false), 3u);
    ++styles[static_cast<size_t>(pick_abrupt(r))];
    EXPECT_LT(static_cast<size_t>(pick_malformed(r)), kMalformedKinds);
  }
  for (int s : styles) EXPECT_GT(s, 0);  // every way out is taken
  EXPECT_TRUE(malformed_is_fatal(MalformedKind::pose_short));
  EXPECT_FALSE(malformed_is_fatal(MalformedKind::bad_json));
}

TEST(ChaosOptions, ParsesAndRefuses) {
  auto p = parse_chaos_options({"--chaos", "20", "--url", "ws://127.0.0.1:9/ws", "--seed", "7", "--chaos-users", "12",
                                "--redis", "127.0.0.1:6379", "--lease-ms", "1000", "--server-pid", "1234",
                                "--chaos-only", "well_behaved,staller", "--json", "r.json", "--quiet"});
  ASSERT_TRUE(p.options) << p.message;
  EXPECT_EQ(p.options->seconds, 20);
  EXPECT_EQ(p.options->seed, 7u);
  EXPECT_EQ(p.options->users, 12u);
  ASSERT_TRUE(p.options->redis);
  EXPECT_EQ(p.options->redis->port, 6379);
  EXPECT_EQ(p.options->lease_ms, 1000u);
  EXPECT_EQ(p.options->server_pid, 1234);
  EXPECT_EQ(p.options->only, (std::vector<ActorKind>{ActorKind::well_behaved, ActorKind::staller}));
  EXPECT_TRUE(p.options->quiet);
  EXPECT_TRUE(wants_chaos({"--url", "x", "--chaos", "5"}));
  EXPECT_FALSE(wants_chaos({"--users", "5"}));
  EXPECT_FALSE(parse_chaos_options({"--chaos", "20"}).options);  // no --url
  EXPECT_FALSE(parse_chaos_options({"--chaos", "20", "--url", "ws://10.1.1.1:9/ws"}).options);
  EXPECT_FALSE(parse_chaos_options({"--chaos", "20", "--url", "ws://127.0.0.1:9/ws", "--redis", "10.0.0.2:6379"}).options);
  EXPECT_FALSE(parse_chaos_options({"--chaos", "20", "--url", "ws://127.0.0.1:9/ws", "--chaos-only", "ghost"}).options);
  EXPECT_FALSE(parse_chaos_options({"--chaos", "0", "--url", "ws://127.0.0.1:9/ws"}).options);
  EXPECT_EQ(parse_chaos_options({"--chaos", "20", "--url", "ws://127.0.0.1:9/ws", "--frobnicate", "1"}).exit_code, 2);
  const auto help = parse_chaos_options({"--chaos", "--help"});
  EXPECT_FALSE(help.options);
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.message.find("usage: embody-sim --chaos"), std::string::npos);
}

Truth two_rooms() {
  Truth t;
  t.connections = 4;
  t.users = 3;
  t.members["a"] = {1, 2};
  t.members["b"] = {3};
  t.observers.push_back({0, "a", 1, {1, 2}, {1, 2}, 0.01});
  t.observers.push_back({1, "b", 3, {3}, {3}, 0.01});
  return t;
}

TEST(ChaosInvariants, GaugesMatchOrSayWhatDiffers) {
  const Truth t = two_rooms();
  MetricValues m = {{"embody_connections", 4}, {"embody_users", 3}, {"embody_rooms", 2}};
  EXPECT_TRUE(compare_gauges(t, m).empty());
  m["embody_users"] = 4;  // a ghost
  m.erase("embody_rooms");
  const auto out = compare_gauges(t, m);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NE(out[0].description.find("embody_users is 4, the actors know of 3"), std::string::npos);
  EXPECT_NE(out[1].description.find("embody_rooms is missing"), std::string::npos);
}

TEST(ChaosInvariants, MembersFindGhostsMissingStaleAndDuplicates) {
  Truth t = two_rooms();
  EXPECT_TRUE(compare_members(t, 0.5).empty());
  t.observers[0].snapshot_ids = {1, 2, 9};  // 9: a ghost
  t.observers[1].snapshot_ids = {3, 3};     // listed twice
  auto out = compare_members(t, 0.5);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NE(out[0].description.find("ghosts {9}"), std::string::npos);
  EXPECT_NE(out[1].description.find("twice"), std::string::npos);
  t = two_rooms();
  t.observers[0].snapshot_ids = {1};
  t.observers[0].peers = {1, 2, 5};
  t.observers[1].snapshot_age_s = 3;
  out = compare_members(t, 0.5);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_NE(out[0].description.find("missing {2}"), std::string::npos);
  EXPECT_EQ(out[1].kind, "peers");
  EXPECT_NE(out[2].description.find("no snapshot for 3 s"), std::string::npos);
}

TEST(ChaosInvariants, MemoryAllowsAQuarterAndSixteenMegabytes) {
  const double mb = 1048576.0;
  EXPECT_FALSE(compare_memory(100 * mb, 140 * mb));
  EXPECT_FALSE(compare_memory(100 * mb, 141 * mb));
  EXPECT_TRUE(compare_memory(100 * mb, 142 * mb));
  EXPECT_DOUBLE_EQ(memory_allowance(0), 16 * mb);
  // A sanitizer build's slack (its quarantine) is passed in, and still bounds it.
  EXPECT_FALSE(compare_memory(140 * mb, 240 * mb, 320));
  EXPECT_TRUE(compare_memory(140 * mb, 520 * mb, 320));
}

TEST(ChaosInvariants, StaleClaimsOnlyForEmptyRoomsLeftAloneLongEnough) {
  const Truth t = two_rooms();
  const std::map<std::string, double> touched = {{"a", 1}, {"gone", 2}, {"recent", 9}};
  const std::vector<std::string> keys = {"embody:room:a", "embody:room:gone", "embody:room:recent",
                                         "embody:room:untouched", "embody:node:n1"};
  const auto out = stale_claims(keys, t, touched, 10.0, 1000);  // 3 x lease = 3 s (+0.5)
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NE(out[0].description.find("embody:room:gone"), std::string::npos);
  EXPECT_NE(out[1].description.find("embody:room:untouched"), std::string::npos);
  EXPECT_TRUE(stale_claims(keys, t, touched, 5.0, 1000).size() == 1);  // only the untouched one
}

TEST(ChaosBook, TruthCountsOpenConnectionsRoomsAndObservers) {
  Book book({ActorKind::well_behaved, ActorKind::staller, ActorKind::abrupt, ActorKind::room_changer}, "ws://n1/ws");
  book.set_open(0, true, "ws://n1/ws");
  book.set_room(0, "a", 10);
  book.set_open(1, true, "ws://n1/ws");
  book.set_room(1, "a", 11);
  book.set_open(2, true, "ws://n1/ws");  // upgraded, no room
  book.set_open(3, true, "ws://n2/ws");  // redirected to another node: not this server's
  book.set_room(3, "b", 12);
  book.set_snapshot(0, {10, 11});
  Truth t = book.truth();
  EXPECT_EQ(t.connections, 3);
  EXPECT_EQ(t.users, 2);
  ASSERT_EQ(t.members.size(), 1u);
  EXPECT_EQ(t.members["a"], (std::set<uint32_t>{10, 11}));
  ASSERT_EQ(t.observers.size(), 1u);  // the staller is in the room but is no observer
  EXPECT_LT(t.observers[0].snapshot_age_s, 1.0);
  book.set_open(1, false, "ws://n1/ws");
  EXPECT_EQ(book.truth().users, 1);
  book.finding("x", "y");
  EXPECT_EQ(book.finding_count(), 1u);
  EXPECT_FALSE(book.all_done());
}

TEST(ChaosLink, ClientFramesAreMaskedAndSized) {
  const std::string text = "hello";
  const auto f = client_frame(1, {reinterpret_cast<const uint8_t*>(text.data()), text.size()}, 0x04030201u);
  ASSERT_EQ(f.size(), 2u + 4 + 5);
  EXPECT_EQ(f[0], 0x81);
  EXPECT_EQ(f[1], 0x80 | 5);
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(f[6 + i] ^ f[2 + (i & 3)], text[i]);
  const std::vector<uint8_t> big(300, 7);
  const auto g = client_frame(2, big, 0, false);
  EXPECT_EQ(g[1], 126);
  EXPECT_EQ(g[2] << 8 | g[3], 300);
  EXPECT_EQ(g.size(), 4u + 300);
}

TEST(ChaosProbe, AvatarIdsFromTheCatalog) {
  EXPECT_EQ(avatar_ids(R"([{"id":"a","name":"A"},{"id":""},{"name":"x"},{"id":"b"}])"),
            (std::vector<std::string>{"a", "b"}));
  EXPECT_TRUE(avatar_ids("not json").empty());
}

}  // namespace
}  // namespace embody::sim::chaos
