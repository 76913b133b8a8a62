// ARM semihosting calls the board makes itself (the console and files go through newlib's librdimon):
// the exit status (SYS_EXIT_EXTENDED, so the host sees main's status, not only "stopped") and the
// command line that `qemu-system-arm -append` passes (SYS_GET_CMDLINE).
#include <cstdio>
#include <cstring>

#include "mcu/board/board.hpp"

namespace {
int semihost(int op, void* arg) {
    register int r0 __asm("r0") = op;
    register void* r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
constexpr int kSysGetCmdline = 0x15, kSysExit = 0x18, kSysExitExtended = 0x20;
constexpr unsigned kApplicationExit = 0x20026;  // ADP_Stopped_ApplicationExit
}  // namespace

namespace mcu {

void exitWith(int status) {
    (void)std::fflush(stdout);
    (void)std::fflush(stderr);
    unsigned block[2] = {kApplicationExit, static_cast<unsigned>(status)};
    (void)semihost(kSysExitExtended, block);
    // A host without the extended call: stopped, status 0 or 1 only.
    (void)semihost(kSysExit, reinterpret_cast<void*>(status == 0 ? kApplicationExit : 0x20023u));
    for (;;) __asm volatile("bkpt 0");
}

bool commandLine(char* buf, std::size_t size) {
    if (size < 2) return false;
    struct { char* p; int n; } block{buf, static_cast<int>(size - 1)};
    if (semihost(kSysGetCmdline, &block) != 0) return false;
    buf[block.n < 0 ? 0 : block.n] = '\0';
    return true;
}

}  // namespace mcu
