// The allocation trap (firmware/alloc_trap.hpp). Every definition here is weak: this object sits in
// libfirmware.a and may be pulled into any program (CppUTest's leak detector has its own operator new,
// which then wins and allocates through the wrapped malloc); the __real_* references are weak too, so a
// program linked without --wrap still links (they are never called there). Built like the loop
// libraries, without exceptions: an allocation that fails with no new_handler aborts with a message
// instead of throwing std::bad_alloc.
#include "firmware/alloc_trap.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>

extern "C" {
void* __real_malloc(std::size_t) __attribute__((weak));
void* __real_calloc(std::size_t, std::size_t) __attribute__((weak));
void* __real_realloc(void*, std::size_t) __attribute__((weak));
void __real_free(void*) __attribute__((weak));
}

namespace {
std::atomic<const char*> g_site{nullptr};
std::atomic<std::uint64_t> g_calls{0};
std::atomic<std::uint64_t> g_allocations{0};

// Formats and writes without the heap (write(2), no stdio), then aborts.
[[noreturn]] void trip(const char* call, std::size_t bytes) {
    const char* site = g_site.exchange(nullptr);  // disarmed: nothing in the abort path trips again
    char buf[256];
    std::size_t n = 0;
    auto put = [&](const char* s) {
        for (; *s && n < sizeof buf - 1; ++s) buf[n++] = *s;
    };
    char num[24];
    int k = 0;
    std::size_t v = bytes;
    do { num[k++] = static_cast<char>('0' + v % 10); v /= 10; } while (v && k < 23);
    put("alloc trap: heap call after init: ");
    put(call);
    put("(");
    while (k > 0 && n < sizeof buf - 1) buf[n++] = num[--k];
    put(" bytes) while armed in '");
    put(site ? site : "?");
    put("'; aborting\n");
    (void)!::write(2, buf, n);
    std::abort();
}

inline void check(const char* call, std::size_t bytes) {
    g_calls.fetch_add(1, std::memory_order_relaxed);
    if (g_site.load(std::memory_order_relaxed)) trip(call, bytes);
}
inline void checkAlloc(const char* call, std::size_t bytes) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    check(call, bytes);
}

[[noreturn]] void outOfMemory(const char* call) {
    static const char head[] = "alloc trap: out of memory in ";
    (void)!::write(2, head, sizeof head - 1);
    (void)!::write(2, call, std::strlen(call));
    (void)!::write(2, ", aborting\n", 11);
    std::abort();
}

// The C allocator behind operator new: the real one in a wrapped link (no second check), else libc's.
void* rawMalloc(std::size_t n) { return __real_malloc ? __real_malloc(n) : std::malloc(n); }
void rawFree(void* p) {
    if (__real_free) __real_free(p);
    else std::free(p);
}
void* rawAligned(std::size_t n, std::size_t al) {
    void* p = nullptr;
    if (al < sizeof(void*)) al = sizeof(void*);
    return posix_memalign(&p, al, n ? n : 1) == 0 ? p : nullptr;
}

// nothrow: nullptr when memory is out and no new_handler frees some; else abort (no exceptions here).
void* newImpl(std::size_t n, const char* call, bool nothrow = false) {
    checkAlloc(call, n);
    if (n == 0) n = 1;
    for (;;) {
        if (void* p = rawMalloc(n)) return p;
        std::new_handler h = std::get_new_handler();
        if (!h) {
            if (nothrow) return nullptr;
            outOfMemory(call);
        }
        h();
    }
}
void* newAligned(std::size_t n, std::align_val_t al, const char* call) {
    checkAlloc(call, n);
    for (;;) {
        if (void* p = rawAligned(n, static_cast<std::size_t>(al))) return p;
        std::new_handler h = std::get_new_handler();
        if (!h) outOfMemory(call);
        h();
    }
}
void deleteImpl(void* p, const char* call) {
    if (!p) return;
    check(call, 0);
    rawFree(p);
}
}  // namespace

extern "C" {
__attribute__((weak)) void* __wrap_malloc(std::size_t n) {
    checkAlloc("malloc", n);
    return __real_malloc(n);
}
__attribute__((weak)) void* __wrap_calloc(std::size_t n, std::size_t s) {
    checkAlloc("calloc", n * s);
    return __real_calloc(n, s);
}
__attribute__((weak)) void* __wrap_realloc(void* p, std::size_t n) {
    checkAlloc("realloc", n);
    return __real_realloc(p, n);
}
__attribute__((weak)) void __wrap_free(void* p) {
    if (p) check("free", 0);
    __real_free(p);
}
}

// The primary forms; the others forward to them as libstdc++'s do, so that a program with another
// replacement of the primary forms (CppUTest's leak detector) keeps matching new/delete pairs.
__attribute__((weak)) void* operator new(std::size_t n) { return newImpl(n, "operator new"); }
__attribute__((weak)) void operator delete(void* p) noexcept { deleteImpl(p, "operator delete"); }
__attribute__((weak)) void* operator new[](std::size_t n) { return ::operator new(n); }
__attribute__((weak)) void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
    return newImpl(n, "operator new", true);
}
__attribute__((weak)) void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
    return newImpl(n, "operator new[]", true);
}
__attribute__((weak)) void operator delete[](void* p) noexcept { ::operator delete(p); }
__attribute__((weak)) void operator delete(void* p, std::size_t) noexcept { ::operator delete(p); }
__attribute__((weak)) void operator delete[](void* p, std::size_t) noexcept { ::operator delete(p); }
// Over-aligned types: posix_memalign and free, a pair of their own.
__attribute__((weak)) void* operator new(std::size_t n, std::align_val_t al) { return newAligned(n, al, "operator new"); }
__attribute__((weak)) void* operator new[](std::size_t n, std::align_val_t al) { return newAligned(n, al, "operator new[]"); }
__attribute__((weak)) void operator delete(void* p, std::align_val_t) noexcept { deleteImpl(p, "operator delete"); }
__attribute__((weak)) void operator delete[](void* p, std::align_val_t) noexcept { deleteImpl(p, "operator delete[]"); }
__attribute__((weak)) void operator delete(void* p, std::size_t, std::align_val_t) noexcept { deleteImpl(p, "operator delete"); }
__attribute__((weak)) void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { deleteImpl(p, "operator delete[]"); }

namespace fw {
namespace alloc_trap {
void arm(const char* site) { g_site.store(site ? site : "?", std::memory_order_relaxed); }
void disarm() { g_site.store(nullptr, std::memory_order_relaxed); }
bool armed() { return g_site.load(std::memory_order_relaxed) != nullptr; }
// A weak __real_malloc is non-null exactly when the link rewrote it (--wrap=malloc).
bool cWrapped() { return __real_malloc != nullptr; }
std::uint64_t calls() { return g_calls.load(std::memory_order_relaxed); }
std::uint64_t allocations() { return g_allocations.load(std::memory_order_relaxed); }
Pause::Pause() : m_site(g_site.exchange(nullptr)) {}
Pause::~Pause() {
    if (m_site) g_site.store(m_site, std::memory_order_relaxed);
}
}  // namespace alloc_trap
}  // namespace fw
