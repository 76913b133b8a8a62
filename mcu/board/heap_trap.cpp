// The heap trap at newlib's level: the image links with --wrap=_malloc_r,_free_r,_realloc_r,_calloc_r
// (mk/mcu.mk), so every C and C++ allocation (malloc, new, std::string, stdio buffers) passes here and
// is counted in the window the program has set. Also operator delete: the loop's polymorphic types
// (hal contracts, fw::AcuBoard) have virtual destructors, whose deleting variants reference it; inside
// the loop window a call is a fault (message, exit 3), elsewhere it frees.
#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <reent.h>

#include "mcu/board/board.hpp"

extern "C" char __heap_start[], __heap_end[];  // the map's heap region (mcu/ld/*.ld)

namespace {
mcu::HeapWindow g_window = mcu::HeapWindow::Init;
std::uint32_t g_calls[static_cast<int>(mcu::HeapWindow::kCount)] = {};
std::ptrdiff_t g_sbrk_now = 0, g_sbrk_peak = 0;  // bytes newlib holds from sbrk (it gives some back)
void count() { ++g_calls[static_cast<int>(g_window)]; }
}  // namespace

extern "C" {
void* __real__malloc_r(_reent*, std::size_t);
void __real__free_r(_reent*, void*);
void* __real__realloc_r(_reent*, void*, std::size_t);
void* __real__calloc_r(_reent*, std::size_t, std::size_t);
void* __real__sbrk_r(_reent*, std::ptrdiff_t);

// newlib's sbrk, the board's: the heap is the map's own region (on the STM32H7 map another bank than
// the stack), bounded; librdimon's weak _sbrk would compare against the stack pointer instead.
void* _sbrk(std::ptrdiff_t incr) {
    static char* brk = __heap_start;
    if (incr < 0 ? brk + incr < __heap_start : incr > __heap_end - brk) {
        errno = ENOMEM;
        return reinterpret_cast<void*>(-1);
    }
    char* prev = brk;
    brk += incr;
    return prev;
}

void* __wrap__malloc_r(_reent* r, std::size_t n) {
    count();
    return __real__malloc_r(r, n);
}
void __wrap__free_r(_reent* r, void* p) {
    if (p) count();  // free(nullptr) is no heap operation
    __real__free_r(r, p);
}
void* __wrap__realloc_r(_reent* r, void* p, std::size_t n) {
    count();
    return __real__realloc_r(r, p, n);
}
void* __wrap__calloc_r(_reent* r, std::size_t n, std::size_t s) {
    count();
    return __real__calloc_r(r, n, s);
}
void* __wrap__sbrk_r(_reent* r, std::ptrdiff_t incr) {
    void* p = __real__sbrk_r(r, incr);
    if (p != reinterpret_cast<void*>(-1)) {
        g_sbrk_now += incr;
        if (g_sbrk_now > g_sbrk_peak) g_sbrk_peak = g_sbrk_now;
    }
    return p;
}
}

namespace {
void deleteTrap(void* p) {
    if (!p) return;
    if (g_window == mcu::HeapWindow::Loop) {
        std::fputs("mcu: operator delete called inside the loop\n", stderr);
        mcu::exitWith(3);
    }
    std::free(p);
}
}  // namespace

void operator delete(void* p) noexcept { deleteTrap(p); }
void operator delete(void* p, std::size_t) noexcept { deleteTrap(p); }
void operator delete[](void* p) noexcept { deleteTrap(p); }
void operator delete[](void* p, std::size_t) noexcept { deleteTrap(p); }

namespace mcu {
void setHeapWindow(HeapWindow w) { g_window = w; }
HeapWindow heapWindow() { return g_window; }
std::uint32_t heapCalls(HeapWindow w) { return g_calls[static_cast<int>(w)]; }
std::size_t heapPeakBytes() { return static_cast<std::size_t>(g_sbrk_peak); }
}  // namespace mcu
