// The mps2-an500 board (QEMU's Cortex-M7 FPGA image, docs/mcu.md): what the processor-in-the-loop
// program asks of it. Startup (vectors, .data/.bss, FPU, painted stack), the SysTick time base,
// semihosting (console through newlib's librdimon, the exit status, the command line) and the heap
// trap at newlib's level (_malloc_r, _free_r, _realloc_r, _calloc_r counted by window).
#pragma once
#include <cstddef>
#include <cstdint>

namespace mcu {

// SysTick on the core clock (25 MHz on mps2-an500), extended to 64 bits by its wrap interrupt.
void sysTickStart();
std::uint64_t sysTicks();           // core clock periods since sysTickStart()
constexpr std::uint32_t kCoreHz = 25'000'000;
// Under `qemu-system-arm -icount shift=0` one instruction is one ns of virtual time, so one SysTick
// period at 25 MHz is 40 instructions: the resolution of instructions().
constexpr std::uint64_t kInsnPerSysTick = 1'000'000'000ull / kCoreHz;
inline std::uint64_t instructions() { return sysTicks() * kInsnPerSysTick; }

// Semihosting: exit status to the host (SYS_EXIT_EXTENDED), the -append command line (SYS_GET_CMDLINE).
[[noreturn]] void exitWith(int status);
bool commandLine(char* buf, std::size_t size);

// Heap calls (malloc, free, realloc, calloc at newlib's _r level, so C++'s new/delete count too)
// per window: the program moves the window; calls are counted in the window current at the call.
enum class HeapWindow : std::uint8_t { Init, Loop, Harness, kCount };
void setHeapWindow(HeapWindow w);
HeapWindow heapWindow();
std::uint32_t heapCalls(HeapWindow w);
std::size_t heapPeakBytes();   // the most newlib held from sbrk at once (bytes)

// The stack, painted at reset from its lowest word up to the reset frame: bytes ever used.
std::size_t stackUsedBytes();
std::size_t stackSizeBytes();

}  // namespace mcu
