#include "tests/support/alloc_counter.hpp"
#include <cstddef>

extern "C" {
void* __real_malloc(std::size_t);
void* __real_calloc(std::size_t, std::size_t);
void* __real_realloc(void*, std::size_t);
void __real_free(void*);
}

namespace {
std::uint64_t g_allocations = 0;
}

extern "C" {
void* __wrap_malloc(std::size_t n) { ++g_allocations; return __real_malloc(n); }
void* __wrap_calloc(std::size_t n, std::size_t s) { ++g_allocations; return __real_calloc(n, s); }
void* __wrap_realloc(void* p, std::size_t n) { ++g_allocations; return __real_realloc(p, n); }
void __wrap_free(void* p) { __real_free(p); }
}

namespace testsupport {
std::uint64_t allocationCount() { return g_allocations; }
}
