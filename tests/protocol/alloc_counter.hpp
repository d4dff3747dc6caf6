// Counts heap allocations made by this thread, so tests can assert that a hot-path call
// allocates nothing (alloc_counter.cpp replaces the global operator new of the test binary).
#pragma once

#include <cstddef>

namespace embody::test {

size_t allocations_on_this_thread();

// Allocations made while it lived.
class AllocationScope {
 public:
  AllocationScope() : start_(allocations_on_this_thread()) {}
  size_t count() const { return allocations_on_this_thread() - start_; }

 private:
  size_t start_;
};

}  // namespace embody::test
