// Counts heap allocations in the test runner (malloc, calloc, realloc and operator new, through the
// programs' allocation trap, firmware/alloc_trap.hpp), so tests can assert that code allocates nothing.
#pragma once
#include <cstdint>

namespace testsupport {
std::uint64_t allocationCount();

// Counts the allocations made between construction and count().
class AllocationScope {
public:
    AllocationScope() : m_start(allocationCount()) {}
    std::uint64_t count() const { return allocationCount() - m_start; }
private:
    std::uint64_t m_start;
};
}  // namespace testsupport
