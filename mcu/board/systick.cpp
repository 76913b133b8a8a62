// The SysTick time base: the core clock, 24-bit down-counter reloaded at 0xFFFFFF, its wrap interrupt
// carrying the upper bits. Also the CPU timer the loop's scheduler times its tasks with: the board
// provides hal::MonotonicCpuTimer (hal/posix_clock.hpp's contract: a monotonic ns counter for
// differences) on it, since the lock-step board holds one.
#include <cstdint>

#include "hal/posix_clock.hpp"
#include "mcu/board/board.hpp"

namespace {
volatile std::uint32_t& reg(std::uintptr_t a) { return *reinterpret_cast<volatile std::uint32_t*>(a); }
constexpr std::uintptr_t kSystCsr = 0xE000E010, kSystRvr = 0xE000E014, kSystCvr = 0xE000E018, kIcsr = 0xE000ED04;
constexpr std::uint32_t kReload = 0xFFFFFFu;
constexpr std::uint32_t kPendStSet = 1u << 26;
volatile std::uint64_t g_wraps = 0;
}  // namespace

extern "C" void SysTick_Handler() { g_wraps = g_wraps + 1; }

namespace mcu {

void sysTickStart() {
    reg(kSystRvr) = kReload;
    reg(kSystCvr) = 0;
    reg(kSystCsr) = 0x7;  // enable, interrupt on wrap, core clock
}

std::uint64_t sysTicks() {
    std::uint32_t primask;
    __asm volatile("mrs %0, primask\n cpsid i" : "=r"(primask)::"memory");
    std::uint64_t w = g_wraps;
    std::uint32_t v = reg(kSystCvr);
    if (reg(kIcsr) & kPendStSet) {  // wrapped since the last interrupt: count it, read past the wrap
        v = reg(kSystCvr);
        ++w;
    }
    __asm volatile("msr primask, %0" ::"r"(primask) : "memory");
    return w * (static_cast<std::uint64_t>(kReload) + 1) + (kReload - v);
}

}  // namespace mcu

std::int64_t hal::MonotonicCpuTimer::nowNs() {
    return static_cast<std::int64_t>(mcu::sysTicks() * (1'000'000'000ull / mcu::kCoreHz));
}
