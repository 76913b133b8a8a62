// Reset and fault entry of the Cortex-M7 image: the vector table (first word the initial stack
// pointer, then the handlers), .data copied from its load address, .bss zeroed, the FPU enabled, the
// stack painted for its high-water mark, the semihosting console, the static constructors, main, and
// its status to the host.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "mcu/board/board.hpp"

extern "C" {
// Linker script symbols (mcu/ld/*.ld).
extern std::uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack, __stack_bottom;
extern void (*__preinit_array_start[])(), (*__preinit_array_end[])();
extern void (*__init_array_start[])(), (*__init_array_end[])();
int main(int argc, char** argv);  // the program's (the PIL's takes none: argc 0 is ignored there)
void initialise_monitor_handles();  // librdimon: stdin, stdout, stderr on the host's console
void Reset_Handler();
void Default_Handler();
void HardFault_Handler();
void SysTick_Handler();
}

// The handle static destructors register with (__cxa_atexit); crtbegin.o, left out by -nostartfiles,
// would define it. The image never returns from main, so none of them runs.
extern "C" {
void* __dso_handle = nullptr;
}

namespace {
constexpr std::uint32_t kPaint = 0xC5C5C5C5u;
volatile std::uint32_t& reg(std::uintptr_t a) { return *reinterpret_cast<volatile std::uint32_t*>(a); }
}  // namespace

// Cortex-M vector table: 16 system entries, then the device's interrupts (none used here).
__attribute__((section(".isr_vector"), used)) void (*const g_vectors[16])() = {
    reinterpret_cast<void (*)()>(&_estack),
    Reset_Handler,
    Default_Handler,    // NMI
    HardFault_Handler,  // HardFault
    HardFault_Handler,  // MemManage
    HardFault_Handler,  // BusFault
    HardFault_Handler,  // UsageFault
    nullptr, nullptr, nullptr, nullptr,
    Default_Handler,    // SVCall
    Default_Handler,    // DebugMonitor
    nullptr,
    Default_Handler,    // PendSV
    SysTick_Handler,
};

extern "C" __attribute__((noreturn)) void Reset_Handler() {
    reg(0xE000ED88) |= 0xFu << 20;  // CPACR: CP10 and CP11 full access (the FPU) before any float code
    __asm volatile("dsb\n isb" ::: "memory");
    std::uint32_t* s = &_sidata;
    for (std::uint32_t* d = &_sdata; d < &_edata;) *d++ = *s++;
    for (std::uint32_t* d = &_sbss; d < &_ebss;) *d++ = 0;
    // Paint the stack below this frame (a 64-byte margin) so stackUsedBytes() finds the deepest word.
    std::uint32_t* sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    for (volatile std::uint32_t* p = &__stack_bottom; p < sp - 16;) *p++ = kPaint;
    initialise_monitor_handles();
    for (auto f = __preinit_array_start; f < __preinit_array_end; ++f) (*f)();
    for (auto f = __init_array_start; f < __init_array_end; ++f) (*f)();
    mcu::exitWith(main(0, nullptr));
}

extern "C" void Default_Handler() {
    std::fputs("mcu: unexpected exception\n", stderr);
    mcu::exitWith(3);
}

extern "C" void HardFault_Handler() {
    const std::uint32_t cfsr = reg(0xE000ED28), hfsr = reg(0xE000ED2C), addr = reg(0xE000ED38);
    std::fprintf(stderr, "mcu: fault: CFSR 0x%08lx HFSR 0x%08lx MMFAR/BFAR 0x%08lx\n", static_cast<unsigned long>(cfsr),
                 static_cast<unsigned long>(hfsr), static_cast<unsigned long>(addr));
    mcu::exitWith(3);
}

namespace mcu {

std::size_t stackSizeBytes() {
    return static_cast<std::size_t>(reinterpret_cast<std::uintptr_t>(&_estack) -
                                    reinterpret_cast<std::uintptr_t>(&__stack_bottom));
}

std::size_t stackUsedBytes() {
    const std::uint32_t* p = &__stack_bottom;
    while (p < &_estack && *p == kPaint) ++p;
    return static_cast<std::size_t>(reinterpret_cast<std::uintptr_t>(&_estack) - reinterpret_cast<std::uintptr_t>(p));
}

}  // namespace mcu
