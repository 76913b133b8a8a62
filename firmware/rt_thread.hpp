// fw::RtSettings and the real-time placement of the ACU's threads (docs/performance.md): the 5 ms
// loop thread at SCHED_FIFO on its own CPU with memory locked, its stack pre-faulted and the timer
// slack at 1 ns; every helper thread (console-log drain) at SCHED_OTHER on the other CPUs; and the
// loop thread's own counters (getrusage RUSAGE_THREAD) between a wake-up and the next sleep.
#pragma once
#if defined(__linux__)
#include <pthread.h>
#endif

#include <cstddef>
#include <cstdint>

namespace fw {

// A helper thread's handle: pthread_t on Linux; a board without threads (the MCU) never starts one,
// and its objects only carry the field.
#if defined(__linux__)
using ThreadHandle = pthread_t;
#else
using ThreadHandle = unsigned long;
#endif

// The loop's deadlines within the 5 ms period, ns of CLOCK_MONOTONIC (the phases, below).
constexpr std::int64_t kLoopPhaseNs = 500'000;

// What hexacu --rt-priority / --rt-cpu and hexsim rt-check set (config keys rt_priority, rt_cpu).
struct RtSettings {
    static constexpr int kMinPriority = 1;
    static constexpr int kMaxPriority = 98;  // 99 is the kernel's own (watchdog, migration threads)
    static constexpr int kDefaultPriority = 80;
    int priority = kDefaultPriority;  // SCHED_FIFO priority of the loop thread
    int cpu = -1;                     // CPU of the loop thread; -1: the last CPU the process may use
    std::int64_t phase_ns = kLoopPhaseNs;  // the loop's deadlines at k x 5 ms + phase_ns (hexsim rt-check --phase-us)
};

// Parses a priority ("80") or a CPU ("1") option value; false with the reason in why (naming text).
bool parseRtPriority(const char* text, int& priority, char* why, std::size_t cap);
bool parseRtCpu(const char* text, int& cpu, char* why, std::size_t cap);
// Parses a loop phase in whole us within the 5 ms period ("1234") into phase_ns; false with the reason.
bool parseRtPhaseUs(const char* text, std::int64_t& phase_ns, char* why, std::size_t cap);
// The CPU the loop runs on: settings.cpu, or the last allowed one for -1; -1 with the reason in why
// when the CPU is not one this process may run on.
int resolveLoopCpu(const RtSettings& s, char* why, std::size_t cap);

// What enterLoopThread achieved: each part separately, so a refused part is reported, never hidden.
struct RtState {
    bool memory_locked = false;   // mlockall(MCL_CURRENT | MCL_FUTURE)
    bool fifo = false;            // SCHED_FIFO at `priority`; false: SCHED_OTHER (not permitted)
    bool pinned = false;          // affinity = {cpu}
    bool slack_min = false;       // PR_SET_TIMERSLACK 1 ns
    bool dma_latency_zero = false;  // /dev/cpu_dma_latency held at 0 us (no deep idle states), as cyclictest
    int priority = 0;
    int cpu = -1;
    int helper_cpus = 0;          // CPUs left to the helper threads (0: they share the loop's one)
    int lock_errno = 0, fifo_errno = 0, pin_errno = 0, slack_errno = 0, dma_errno = 0;
    std::size_t stack_prefaulted = 0;  // bytes of the loop thread's stack touched before the loop
};

// Stack pre-faulted below the caller's frame: the loop's deepest path is about 10 KB (make stack-report).
constexpr std::size_t kLoopStackPrefault = 256 * 1024;
// Helper threads' stack: the log drain needs a few KB (fprintf); small, so mlockall locks little.
constexpr std::size_t kHelperStack = 128 * 1024;

// Makes the calling thread the loop thread (name "hexacu-loop"). Call after the helper threads are
// started (they then do not inherit SCHED_FIFO) and before the first cycle.
RtState enterLoopThread(const RtSettings& s);
// The PM QoS request stays open for the life of the process (closing the file would drop it).
// One line per part that was refused, on stderr, prefixed (e.g. "hexacu: "): "warning: ...".
void printRtWarnings(const RtState& st, const char* prefix);
// One line on stdout: "PREFIXloop thread SCHED_FIFO 80 on CPU 1 (helpers on 1 other CPU), memory locked, ...".
void printRtState(const RtState& st, const char* prefix);

// Starts a helper thread: SCHED_OTHER (explicit, not inherited), kHelperStack bytes of stack, on
// every allowed CPU but the loop's when there are two or more, named `name` (at most 15 chars).
// False with errno's reason in why when the thread cannot be created.
bool startHelperThread(ThreadHandle& thread, void* (*body)(void*), void* arg, const RtSettings& s, const char* name,
                       char* why, std::size_t cap);

// A helper thread started elsewhere (the correction loader's worker, fw::CorrLoader), placed as
// startHelperThread would: SCHED_OTHER (its nice value kept), on every allowed CPU but the loop's when
// there are two or more, named `name`. False with the reason in why.
bool placeHelperThread(ThreadHandle thread, const RtSettings& s, const char* name, char* why, std::size_t cap);

// The phases of the ACU's threads on CLOCK_MONOTONIC (docs/performance.md, "The phases"). Linux runs
// its periodic tick at whole multiples of 1/HZ (HZ 100, 250 or 1000: 10, 4 or 1 ms), so a loop whose
// deadlines fell on whole milliseconds would meet the tick's interrupt every 20 ms or more often (with
// HZ 250, one wake-up in four about 15 us later on the 2-CPU VM). The loop's deadlines are therefore at
// k x hal::kTickNs + kLoopPhaseNs (0.5 ms from every tick, HZ 100 to 1000), and the helpers' periodic
// wake-ups away from them (helperPause: 2.5 ms; the TCS thread's 1 ms polls from helperPhaseAtOrAfter
// on: 0.5 ms), so that no helper's timer, wake-up or run meets the loop's.
// The first loop deadline (k x kTickNs + phase_ns) at or after now_ns, ns.
std::int64_t loopPhaseAtOrAfter(std::int64_t now_ns, std::int64_t phase_ns = kLoopPhaseNs);
// The first helper wake-up time (a loop deadline + kTickNs / 2) at or after earliest_ns, ns.
std::int64_t helperPhaseAtOrAfter(std::int64_t earliest_ns);
// A helper thread's pause between two passes: at least pause_ns, to the next helper phase
// (hal::PosixClock::waitUntil: clock_nanosleep TIMER_ABSTIME on CLOCK_MONOTONIC).
void helperPause(std::int64_t pause_ns);

// The calling thread's own counters (getrusage RUSAGE_THREAD).
struct ThreadCounters {
    std::int64_t minor_faults = 0, major_faults = 0, voluntary = 0, involuntary = 0;
};
bool readThreadCounters(ThreadCounters& c);

// Per-cycle counts of the loop thread between its wake-up and the end of its cycle (before the next
// sleep), summed over the cycles after the first `warmup` ones. Two getrusage calls a cycle: only
// when a board asks for them (hexsim rt-check --counters), never in hexacu.
struct CycleCounters {
    std::uint64_t warmup = 200;     // cycles not counted (boot, first touches of code and data)
    std::uint64_t cycles = 0;       // cycles counted
    std::uint64_t seen = 0;         // cycles observed, warm-up included
    ThreadCounters sum;             // over the counted cycles
    std::uint64_t cycles_with_fault = 0, cycles_with_voluntary = 0;
    std::uint64_t read_errors = 0;
    ThreadCounters at_wake;
    void atWake();
    void atEnd();
};

}  // namespace fw
