#include "firmware/rt_thread.hpp"

#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "hal/posix_clock.hpp"

namespace fw {

namespace {

bool parseInt(const char* text, long lo, long hi, long& v) {
    if (!text || !*text) return false;
    char* end = nullptr;
    errno = 0;
    v = std::strtol(text, &end, 10);
    return errno == 0 && *end == '\0' && v >= lo && v <= hi;
}

int countCpus(const cpu_set_t& set) { return CPU_COUNT(&set); }

// Touches every page of `bytes` of stack below the caller, so that the loop's deepest path never
// faults a stack page in (with MCL_FUTURE the touched pages stay resident).
__attribute__((noinline)) std::size_t prefaultStack() {
    volatile unsigned char buf[kLoopStackPrefault];
    for (std::size_t i = 0; i < sizeof buf; i += 4096) buf[i] = 0;
    buf[sizeof buf - 1] = 0;
    return sizeof buf;
}

// The open PM QoS request: the kernel keeps the CPUs out of idle states slower than the value written
// for as long as the file stays open.
int g_dma_latency_fd = -1;

// Holds /dev/cpu_dma_latency at 0 us; 0 or errno.
int holdZeroDmaLatency() {
    if (g_dma_latency_fd >= 0) return 0;
    const int fd = open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
    if (fd < 0) return errno;
    const std::int32_t zero = 0;
    if (write(fd, &zero, sizeof zero) != static_cast<ssize_t>(sizeof zero)) {
        const int e = errno;
        (void)close(fd);  // the request failed: nothing to keep
        return e ? e : EIO;
    }
    g_dma_latency_fd = fd;
    return 0;
}

// The helpers' CPUs: every allowed one but the loop's when there are two or more; false when the
// mask is the whole allowed set (one CPU: the helpers share it, below the loop).
bool helperCpus(const RtSettings& s, cpu_set_t& set) {
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) != 0 || countCpus(set) < 2) return false;
    char ignored[120];
    const int loop_cpu = resolveLoopCpu(s, ignored, sizeof ignored);
    if (loop_cpu >= 0) CPU_CLR(loop_cpu, &set);
    return true;
}

}  // namespace

bool parseRtPriority(const char* text, int& priority, char* why, std::size_t cap) {
    long v = 0;
    if (!parseInt(text, RtSettings::kMinPriority, RtSettings::kMaxPriority, v)) {
        std::snprintf(why, cap, "real-time priority is not an integer in [%d, %d]: '%s'", RtSettings::kMinPriority,
                      RtSettings::kMaxPriority, text ? text : "");
        return false;
    }
    priority = static_cast<int>(v);
    return true;
}

bool parseRtCpu(const char* text, int& cpu, char* why, std::size_t cap) {
    long v = 0;
    if (!parseInt(text, -1, CPU_SETSIZE - 1, v)) {
        std::snprintf(why, cap, "real-time CPU is not a CPU number (0, 1, ...; -1: the last one): '%s'", text ? text : "");
        return false;
    }
    cpu = static_cast<int>(v);
    return true;
}

bool parseRtPhaseUs(const char* text, std::int64_t& phase_ns, char* why, std::size_t cap) {
    long v = 0;
    if (!parseInt(text, 0, hal::kTickNs / 1000 - 1, v)) {
        std::snprintf(why, cap, "the loop's phase wants whole us in [0, %lld): '%s'", static_cast<long long>(hal::kTickNs / 1000),
                      text ? text : "");
        return false;
    }
    phase_ns = static_cast<std::int64_t>(v) * 1000;
    return true;
}

int resolveLoopCpu(const RtSettings& s, char* why, std::size_t cap) {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) != 0) {
        std::snprintf(why, cap, "cannot read the CPU affinity: %s", std::strerror(errno));
        return -1;
    }
    if (s.cpu >= 0) {
        if (s.cpu < CPU_SETSIZE && CPU_ISSET(s.cpu, &set)) return s.cpu;
        std::snprintf(why, cap, "real-time CPU %d is not one this process may run on (%d allowed)", s.cpu, countCpus(set));
        return -1;
    }
    for (int c = CPU_SETSIZE - 1; c >= 0; --c)
        if (CPU_ISSET(c, &set)) return c;
    std::snprintf(why, cap, "no CPU in the affinity mask");
    return -1;
}

RtState enterLoopThread(const RtSettings& s) {
    RtState st;
    st.priority = s.priority;
    char why[160];
    st.cpu = resolveLoopCpu(s, why, sizeof why);
    cpu_set_t all;
    CPU_ZERO(&all);
    if (sched_getaffinity(0, sizeof all, &all) == 0) st.helper_cpus = countCpus(all) >= 2 ? countCpus(all) - 1 : 0;
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) st.memory_locked = true;
    else st.lock_errno = errno;
    if (prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) == 0) st.slack_min = true;
    else st.slack_errno = errno;
    st.dma_errno = holdZeroDmaLatency();
    st.dma_latency_zero = st.dma_errno == 0;
    if (st.cpu >= 0) {
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(st.cpu, &one);
        const int rc = pthread_setaffinity_np(pthread_self(), sizeof one, &one);
        if (rc == 0) st.pinned = true;
        else st.pin_errno = rc;
    } else {
        st.pin_errno = EINVAL;
    }
    sched_param sp;
    std::memset(&sp, 0, sizeof sp);
    sp.sched_priority = s.priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) st.fifo = true;
    else st.fifo_errno = rc;
    st.stack_prefaulted = prefaultStack();
    return st;
}

void printRtWarnings(const RtState& st, const char* prefix) {
    if (!st.memory_locked)
        std::fprintf(stderr, "%swarning: mlockall failed (%s): pages may fault in the loop\n", prefix,
                     std::strerror(st.lock_errno));
    if (!st.fifo)
        std::fprintf(stderr, "%swarning: SCHED_FIFO %d not permitted (%s): the loop runs at SCHED_OTHER\n", prefix,
                     st.priority, std::strerror(st.fifo_errno));
    if (!st.pinned)
        std::fprintf(stderr, "%swarning: the loop thread is not pinned to CPU %d (%s)\n", prefix, st.cpu,
                     std::strerror(st.pin_errno));
    if (!st.slack_min)
        std::fprintf(stderr, "%swarning: timer slack not set to 1 ns (%s)\n", prefix, std::strerror(st.slack_errno));
    if (!st.dma_latency_zero)
        std::fprintf(stderr, "%swarning: /dev/cpu_dma_latency not held at 0 us (%s): idle states may delay wake-ups\n",
                     prefix, std::strerror(st.dma_errno));
}

void printRtState(const RtState& st, const char* prefix) {
    if (st.fifo) std::printf("%sloop thread SCHED_FIFO %d", prefix, st.priority);
    else std::printf("%sloop thread SCHED_OTHER (SCHED_FIFO %d not permitted: fallback)", prefix, st.priority);
    if (st.pinned) std::printf(" on CPU %d", st.cpu);
    else std::printf(" on any CPU (not pinned)");
    if (st.helper_cpus > 0) std::printf(", helper threads SCHED_OTHER on the %d other CPU%s", st.helper_cpus, st.helper_cpus > 1 ? "s" : "");
    else std::printf(", helper threads SCHED_OTHER on the same CPU (one CPU)");
    std::printf(", memory %s, timer slack %s, cpu_dma_latency %s, %zu KiB of stack pre-faulted\n",
                st.memory_locked ? "locked" : "NOT locked", st.slack_min ? "1 ns" : "default",
                st.dma_latency_zero ? "0 us" : "NOT held", st.stack_prefaulted / 1024);
}

bool startHelperThread(ThreadHandle& thread, void* (*body)(void*), void* arg, const RtSettings& s, const char* name,
                       char* why, std::size_t cap) {
    pthread_attr_t attr;
    int rc = pthread_attr_init(&attr);
    if (rc != 0) {
        std::snprintf(why, cap, "pthread_attr_init: %s", std::strerror(rc));
        return false;
    }
    sched_param sp;
    std::memset(&sp, 0, sizeof sp);
    rc = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    if (rc == 0) rc = pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
    if (rc == 0) rc = pthread_attr_setschedparam(&attr, &sp);
    if (rc == 0) rc = pthread_attr_setstacksize(&attr, kHelperStack);
    cpu_set_t set;
    if (rc == 0 && helperCpus(s, set)) rc = pthread_attr_setaffinity_np(&attr, sizeof set, &set);
    if (rc == 0) rc = pthread_create(&thread, &attr, body, arg);
    (void)pthread_attr_destroy(&attr);  // cannot fail on an initialised attr (glibc)
    if (rc != 0) {
        std::snprintf(why, cap, "cannot start the %s thread: %s", name, std::strerror(rc));
        return false;
    }
    (void)pthread_setname_np(thread, name);  // a name is for ps and perf only
    return true;
}

bool placeHelperThread(ThreadHandle thread, const RtSettings& s, const char* name, char* why, std::size_t cap) {
    int policy = 0;
    sched_param sp;
    std::memset(&sp, 0, sizeof sp);
    int rc = pthread_getschedparam(thread, &policy, &sp);
    if (rc == 0 && policy != SCHED_OTHER) {
        std::memset(&sp, 0, sizeof sp);
        rc = pthread_setschedparam(thread, SCHED_OTHER, &sp);
    }
    cpu_set_t set;
    if (rc == 0 && helperCpus(s, set)) rc = pthread_setaffinity_np(thread, sizeof set, &set);
    if (rc != 0) {
        std::snprintf(why, cap, "cannot place the %s thread: %s", name, std::strerror(rc));
        return false;
    }
    (void)pthread_setname_np(thread, name);  // a name is for ps and perf only
    return true;
}

bool readThreadCounters(ThreadCounters& c) {
    rusage ru;
    if (getrusage(RUSAGE_THREAD, &ru) != 0) return false;
    c.minor_faults = ru.ru_minflt;
    c.major_faults = ru.ru_majflt;
    c.voluntary = ru.ru_nvcsw;
    c.involuntary = ru.ru_nivcsw;
    return true;
}

void CycleCounters::atWake() {
    if (!readThreadCounters(at_wake)) ++read_errors;
}

void CycleCounters::atEnd() {
    ThreadCounters now;
    if (!readThreadCounters(now)) {
        ++read_errors;
        return;
    }
    if (seen++ < warmup) return;
    ++cycles;
    const std::int64_t faults = (now.minor_faults - at_wake.minor_faults) + (now.major_faults - at_wake.major_faults);
    const std::int64_t vol = now.voluntary - at_wake.voluntary;
    sum.minor_faults += now.minor_faults - at_wake.minor_faults;
    sum.major_faults += now.major_faults - at_wake.major_faults;
    sum.voluntary += vol;
    sum.involuntary += now.involuntary - at_wake.involuntary;
    if (faults > 0) ++cycles_with_fault;
    if (vol > 0) ++cycles_with_voluntary;
}

std::int64_t loopPhaseAtOrAfter(std::int64_t now_ns, std::int64_t phase_ns) {
    std::int64_t r = (now_ns - phase_ns) % hal::kTickNs;
    if (r < 0) r += hal::kTickNs;  // a clock near its zero (a simulated one)
    return r == 0 ? now_ns : now_ns - r + hal::kTickNs;
}

std::int64_t helperPhaseAtOrAfter(std::int64_t earliest_ns) {
    return loopPhaseAtOrAfter(earliest_ns - hal::kTickNs / 2) + hal::kTickNs / 2;
}

void helperPause(std::int64_t pause_ns) {
    hal::PosixClock clock;
    (void)clock.waitUntil(helperPhaseAtOrAfter(clock.monotonicNs() + pause_ns));  // fails only with a bad time
}

}  // namespace fw
