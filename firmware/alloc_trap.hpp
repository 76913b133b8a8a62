// The allocation trap of the host programs (hexsim): while armed, any heap call (malloc, calloc,
// realloc, free, operator new/delete) aborts the process with a message naming the call and the site.
// Coverage: operator new/delete always (replaced here); the C calls only in a program linked with
// -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free (hexsim: mk/perf.mk). Allocations made
// inside shared libraries' C code (glibc's own stdio buffers) are not seen in a dynamic link.
#pragma once
#include <cstdint>

namespace sim {
namespace alloc_trap {

// From now on every allocation aborts; `site` (a string literal) is printed in the message.
void arm(const char* site);
void disarm();
bool armed();
// True when the program was linked with --wrap=malloc (the C calls are covered).
bool cWrapped();
// Heap calls seen by the trap (armed or not): operator new plus the wrapped C calls.
std::uint64_t calls();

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
}  // namespace sim
