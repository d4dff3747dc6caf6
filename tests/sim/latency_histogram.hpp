// A latency histogram that any thread may add to (relaxed atomics, no locks, no allocation after
// construction): 10 us buckets up to 2 s, then 10 ms buckets up to 120 s (an overloaded server
// queues for seconds), one overflow bucket, the exact maximum kept on the side. Percentiles are
// read back in milliseconds (the upper edge of the bucket, never above the maximum).
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <memory>

namespace embody::sim {

class LatencyHistogram {
 public:
  static constexpr int64_t kBucketNs = 10'000;
  static constexpr size_t kFine = 200'000;         // 10 us buckets: 0 .. 2 s
  static constexpr int64_t kCoarseNs = 10'000'000;
  static constexpr size_t kCoarse = 11'800;        // 10 ms buckets: 2 .. 120 s
  static constexpr size_t kBuckets = kFine + kCoarse;

  static size_t bucket_of(int64_t ns) {
    const int64_t fine_end = static_cast<int64_t>(kFine) * kBucketNs;
    if (ns < fine_end) return static_cast<size_t>(ns / kBucketNs);
    return std::min<size_t>(kFine + static_cast<size_t>((ns - fine_end) / kCoarseNs), kBuckets);
  }
  static double upper_ms(size_t i) {
    if (i < kFine) return static_cast<double>((i + 1) * kBucketNs) / 1e6;
    return (static_cast<double>(kFine) * kBucketNs + static_cast<double>(i - kFine + 1) * kCoarseNs) / 1e6;
  }

  LatencyHistogram() : buckets_(std::make_unique<std::atomic<uint32_t>[]>(kBuckets + 1)) {}

  void record(int64_t ns) {
    if (ns < 0) ns = 0;
    const size_t i = bucket_of(ns);
    buckets_[i].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    sum_ns_.fetch_add(static_cast<uint64_t>(ns), std::memory_order_relaxed);
    int64_t m = max_ns_.load(std::memory_order_relaxed);
    while (ns > m && !max_ns_.compare_exchange_weak(m, ns, std::memory_order_relaxed)) {
    }
  }

  uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  double mean_ms() const {
    const uint64_t n = count();
    return n ? static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) / n / 1e6 : 0.0;
  }
  double max_ms() const { return static_cast<double>(max_ns_.load(std::memory_order_relaxed)) / 1e6; }

  // The p-quantile (p in [0, 1]) as the upper edge of its bucket, never above the maximum;
  // 0 when empty.
  double percentile_ms(double p) const {
    const uint64_t n = count();
    if (n == 0) return 0.0;
    const uint64_t rank = std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(p * static_cast<double>(n))));
    uint64_t seen = 0;
    for (size_t i = 0; i <= kBuckets; ++i) {
      seen += buckets_[i].load(std::memory_order_relaxed);
      if (seen >= rank) return std::min(upper_ms(i), max_ms());
    }
    return max_ms();
  }

  // Not atomic as a whole: for the once-a-second progress view only.
  void clear() {
    for (size_t i = 0; i <= kBuckets; ++i) buckets_[i].store(0, std::memory_order_relaxed);
    count_.store(0, std::memory_order_relaxed);
    sum_ns_.store(0, std::memory_order_relaxed);
    max_ns_.store(0, std::memory_order_relaxed);
  }

 private:
  std::unique_ptr<std::atomic<uint32_t>[]> buckets_;
  std::atomic<uint64_t> count_{0};
  std::atomic<uint64_t> sum_ns_{0};
  std::atomic<int64_t> max_ns_{0};
};

}  // namespace embody::sim
