// fw::alloc_trap: the one allocation trap of every program (hexacu, hexsim, the unit-test runner).
// While armed, any heap call (malloc, calloc, realloc, free, operator new/delete) aborts the process
// with a message naming the call and the site; armed or not, it counts them (the tests' allocation
// counter). Coverage: operator new/delete always (replaced here); the C calls only in a program linked
// with -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free (hexacu: mk/can.mk, hexsim:
// mk/perf.mk, the test runner: Makefile). Allocations made inside shared libraries' C code (glibc's
// own stdio buffers) are not seen in a dynamic link; the static hexacu wraps libc's too.
// The loop's own objects reference no operator delete (their interfaces have protected non-virtual
// destructors, docs/mcu.md): the delete replaced here is the one of the Linux programs' containers
// and the host tools, trapped while armed like any heap call.
#pragma once
#include <cstdint>

namespace fw {
namespace alloc_trap {

// From now on every allocation aborts; `site` (a string literal) is printed in the message.
void arm(const char* site);
void disarm();
bool armed();
// True when the program was linked with --wrap=malloc (the C calls are covered).
bool cWrapped();
// Heap calls seen by the trap (armed or not): operator new/delete plus the wrapped C calls.
std::uint64_t calls();
// Of those, the allocating ones (malloc, calloc, realloc, operator new): what a test counts.
std::uint64_t allocations();

// Disarms for the lifetime of the object, re-arms at its end if it was armed (output between ticks).
class Pause {
public:
    Pause();
    ~Pause();
    Pause(const Pause&) = delete;
    Pause& operator=(const Pause&) = delete;
private:
    const char* m_site;
};

}  // namespace alloc_trap
}  // namespace fw
