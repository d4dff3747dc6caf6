// A token bucket per address group (session/address_group.hpp), in a table with a hard bound: the
// rate of uploads (avatars/avatar_uploads) and of rooms created (client_session) from one address.
//
// The table forgets a group only once its bucket has refilled (a full bucket is the same as none:
// a group seen again starts full either way), so rotating through new addresses never resets the
// limit of one that drained its bucket. Past the hard bound, while every bucket in it is still
// refilling, a group not in the table is refused (table_full) rather than any limit forgotten.
// Entries are kept in the order their buckets refill: forgetting the refilled ones costs
// O(log n) each, once, and nothing scans the table. A take forgets at most kForgetPerTake of them
// (a whole table refilling at once cost one take 9.5 ms at 100,000 groups, under the caller's
// locks); a refilled bucket still held is as good as a new one, and a table at its bound with a
// refilled bucket at the front frees that place before it refuses anyone.
//
// Thread-safe (one mutex; a take is a hash look-up and two ordered-map steps). Time is passed in
// (seconds on any monotonic clock), as TokenBucket takes it, so tests drive it with made-up clocks.
// Header-only: the app library (uploads) uses it as well as session/.
#pragma once

#include <cstddef>
#include <map>
#include <mutex>
#include <unordered_map>

#include "session/address_group.hpp"
#include "session/token_bucket.hpp"

namespace embody::server {

class RateTable {
 public:
  // About 160 bytes a group (two nodes, the bucket; measured): some 16 MB at the bound. Only groups
  // whose bucket is not yet full are held, so reaching it takes that many distinct groups within
  // one refill time (10 s for one upload at 6 a minute, 1 s for one room at 60 a minute).
  static constexpr size_t kDefaultMaxGroups = 100000;
  static constexpr size_t kForgetPerTake = 32;

  enum class Verdict {
    taken,       // the group had a token: go on
    empty,       // the group's bucket is empty: refuse, it is over its rate
    table_full,  // a group not in the table, which holds max_groups buckets still refilling: refuse
  };

  // `per_second` tokens a second per group, at most `burst` saved up (a new group starts full).
  RateTable(double per_second, double burst, size_t max_groups = kDefaultMaxGroups)
      : per_second_(per_second), burst_(burst), max_groups_(max_groups) {}
  RateTable(const RateTable&) = delete;
  RateTable& operator=(const RateTable&) = delete;

  // Takes one token from `group`'s bucket at `now`. Never forgets a bucket that is not full.
  Verdict take(const AddressGroup& group, double now) {
    std::lock_guard lock(mutex_);
    forget_refilled(now);
    auto it = entries_.find(group);
    if (it == entries_.end()) {
      if (entries_.size() >= max_groups_) return Verdict::table_full;
      it = entries_.emplace(group, Entry{TokenBucket(per_second_, burst_), {}}).first;
    } else {
      by_full_at_.erase(it->second.position);
    }
    const bool taken = it->second.bucket.take(now);
    it->second.position = by_full_at_.emplace(it->second.bucket.full_at(), group);
    return taken ? Verdict::taken : Verdict::empty;
  }

  // Groups held: those whose bucket is still refilling, and refilled ones not yet forgotten.
  size_t size() const {
    std::lock_guard lock(mutex_);
    return entries_.size();
  }
  double per_second() const { return per_second_; }
  double burst() const { return burst_; }
  size_t max_groups() const { return max_groups_; }

 private:
  using ByFullAt = std::multimap<double, AddressGroup>;
  struct Entry {
    TokenBucket bucket;
    ByFullAt::iterator position;  // this group's place in by_full_at_
  };

  void forget_refilled(double now) {
    for (size_t n = 0;
         n < kForgetPerTake && !by_full_at_.empty() && by_full_at_.begin()->first <= now; ++n) {
      entries_.erase(by_full_at_.begin()->second);
      by_full_at_.erase(by_full_at_.begin());
    }
  }

  const double per_second_, burst_;
  const size_t max_groups_;
  mutable std::mutex mutex_;
  std::unordered_map<AddressGroup, Entry, AddressGroupHash> entries_;
  ByFullAt by_full_at_;  // every entry once, by when its bucket is full again
};

}  // namespace embody::server
