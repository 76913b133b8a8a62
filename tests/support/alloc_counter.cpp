// The tests count allocations with the programs' own trap (firmware/alloc_trap.cpp): the runner is
// linked with --wrap=malloc,calloc,realloc,free (Makefile), so every C heap call and operator new of
// the tested code passes through it.
#include "tests/support/alloc_counter.hpp"
#include "firmware/alloc_trap.hpp"

namespace testsupport {
std::uint64_t allocationCount() { return fw::alloc_trap::allocations(); }
}
