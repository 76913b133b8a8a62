// fw::RtSettings parsing, the loop CPU's resolution, fw::startHelperThread's placement (SCHED_OTHER,
// off the loop's CPU) and fw::CycleCounters (what it counts, the warm-up it leaves out).
#include "firmware/rt_thread.hpp"

#include <sched.h>
#include <sys/mman.h>

#include "CppUTest/TestHarness.h"

namespace {

cpu_set_t allowedCpus() {
    cpu_set_t set;
    CPU_ZERO(&set);
    (void)sched_getaffinity(0, sizeof set, &set);  // the test runner's own mask: always readable
    return set;
}

int lastAllowed() {
    const cpu_set_t set = allowedCpus();
    for (int c = CPU_SETSIZE - 1; c >= 0; --c)
        if (CPU_ISSET(c, &set)) return c;
    return -1;
}

struct Seen {
    int policy = -2;
    cpu_set_t cpus;
};

void* probe(void* arg) {
    Seen& s = *static_cast<Seen*>(arg);
    s.policy = sched_getscheduler(0);
    CPU_ZERO(&s.cpus);
    (void)sched_getaffinity(0, sizeof s.cpus, &s.cpus);
    return nullptr;
}

}  // namespace

TEST_GROUP(RtThread){};

TEST(RtThread, PriorityMustBeAnIntegerFrom1To98) {
    char why[200] = {};
    int p = 0;
    CHECK_TRUE(fw::parseRtPriority("1", p, why, sizeof why));
    LONGS_EQUAL(1, p);
    CHECK_TRUE(fw::parseRtPriority("98", p, why, sizeof why));
    LONGS_EQUAL(98, p);
    for (const char* bad : {"0", "99", "", "8x", "-5", "80.5"}) {
        p = 42;
        CHECK_FALSE_TEXT(fw::parseRtPriority(bad, p, why, sizeof why), bad);
        LONGS_EQUAL(42, p);  // nothing half-applied
        char quoted[32];
        std::snprintf(quoted, sizeof quoted, "'%s'", bad);
        CHECK_TEXT(std::strstr(why, quoted) != nullptr, why);
    }
}

TEST(RtThread, CpuIsANumberOrMinusOne) {
    char why[200] = {};
    int c = 7;
    CHECK_TRUE(fw::parseRtCpu("-1", c, why, sizeof why));
    LONGS_EQUAL(-1, c);
    CHECK_TRUE(fw::parseRtCpu("0", c, why, sizeof why));
    LONGS_EQUAL(0, c);
    CHECK_FALSE(fw::parseRtCpu("abc", c, why, sizeof why));
    CHECK_TEXT(std::strstr(why, "'abc'") != nullptr, why);
    CHECK_FALSE(fw::parseRtCpu("-2", c, why, sizeof why));
}

TEST(RtThread, MinusOneIsTheLastAllowedCpuAndAForeignCpuIsRefused) {
    char why[200] = {};
    fw::RtSettings s;
    LONGS_EQUAL(lastAllowed(), fw::resolveLoopCpu(s, why, sizeof why));
    s.cpu = lastAllowed();
    LONGS_EQUAL(lastAllowed(), fw::resolveLoopCpu(s, why, sizeof why));
    s.cpu = CPU_SETSIZE - 1;  // no machine here has 1024 CPUs
    LONGS_EQUAL(-1, fw::resolveLoopCpu(s, why, sizeof why));
    CHECK_TEXT(std::strstr(why, "real-time CPU 1023 is not one this process may run on") != nullptr, why);
}

TEST(RtThread, HelperThreadIsSchedOtherAndOffTheLoopCpu) {
    fw::RtSettings s;
    s.cpu = lastAllowed();
    Seen seen;
    pthread_t t;
    char why[200] = {};
    CHECK_TEXT(fw::startHelperThread(t, &probe, &seen, s, "rt-test-helper", why, sizeof why), why);
    LONGS_EQUAL(0, pthread_join(t, nullptr));
    LONGS_EQUAL(SCHED_OTHER, seen.policy);
    const cpu_set_t all = allowedCpus();
    if (CPU_COUNT(&all) >= 2) {
        CHECK_FALSE(CPU_ISSET(s.cpu, &seen.cpus));
        LONGS_EQUAL(CPU_COUNT(&all) - 1, CPU_COUNT(&seen.cpus));
    } else {
        LONGS_EQUAL(1, CPU_COUNT(&seen.cpus));  // one CPU: shared, below the loop
        CHECK_TRUE(CPU_ISSET(s.cpu, &seen.cpus));
    }
}

TEST(RtThread, CycleCountersSeeAFreshPageAndLeaveTheWarmupOut) {
    const std::size_t bytes = 64 * 4096;
    void* mem = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    CHECK(mem != MAP_FAILED);
    fw::CycleCounters c;
    c.warmup = 1;
    c.atWake();  // warm-up cycle: not counted, whatever happens in it
    c.atEnd();
    LONGS_EQUAL(0, c.cycles);
    c.atWake();
    volatile unsigned char* p = static_cast<unsigned char*>(mem);
    for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 1;  // 64 first touches: 64 minor faults
    c.atEnd();
    LONGS_EQUAL(1, c.cycles);
    LONGS_EQUAL(2, c.seen);
    CHECK_TRUE(c.sum.minor_faults >= 64);
    LONGS_EQUAL(1, c.cycles_with_fault);
    LONGS_EQUAL(0, c.read_errors);
    (void)munmap(mem, bytes);  // the test's own mapping: nothing to check
}

// The loop's deadlines at k x 5 ms + 0.5 ms: never on a whole millisecond, where Linux's tick falls
// (HZ 100, 250, 1000); the helpers' wake-ups 2.5 ms from them.
TEST(RtThread, LoopDeadlinesAreHalfAMillisecondFromEveryTickAndTheHelpersHalfAPeriodFromThem) {
    const std::int64_t ms = 1'000'000;
    LONGS_EQUAL(500'000, fw::loopPhaseAtOrAfter(0));
    LONGS_EQUAL(500'000, fw::loopPhaseAtOrAfter(500'000));  // on the phase: itself
    LONGS_EQUAL(5'500'000, fw::loopPhaseAtOrAfter(500'001));
    LONGS_EQUAL(3'000'000, fw::helperPhaseAtOrAfter(0));
    LONGS_EQUAL(3'000'000, fw::helperPhaseAtOrAfter(3'000'000));
    LONGS_EQUAL(8'000'000, fw::helperPhaseAtOrAfter(3'000'001));
    for (std::int64_t now = 86'400 * 1000 * ms - 7 * ms; now < 86'400 * 1000 * ms + 7 * ms; now += 123'457) {
        const std::int64_t d = fw::loopPhaseAtOrAfter(now);
        CHECK(d >= now && d < now + 5 * ms);
        LONGS_EQUAL(ms / 2, d % ms);              // 0.5 ms from the tick of any HZ dividing 1000
        LONGS_EQUAL(ms / 2, d % (5 * ms));        // every deadline on the one phase
        const std::int64_t h = fw::helperPhaseAtOrAfter(now);
        CHECK(h >= now && h < now + 5 * ms);
        LONGS_EQUAL(3 * ms, h % (5 * ms));        // 2.5 ms after a loop deadline, 2.5 ms before the next
    }
}
