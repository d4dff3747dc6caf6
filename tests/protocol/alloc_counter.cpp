#include "alloc_counter.hpp"

#include <cstdlib>
#include <new>

namespace {
thread_local size_t g_allocations = 0;
}

size_t embody::test::allocations_on_this_thread() { return g_allocations; }

// Replacing these two covers new, new[] and the nothrow forms in libstdc++ (they call them).
void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
