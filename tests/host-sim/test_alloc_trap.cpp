// The allocation trap (firmware/alloc_trap.hpp) in the real program: build/hexsim (next to this runner's
// folder) is run as a child with a debug option that allocates after init, and for a long run that must
// not allocate at all; and `hexsim ticks --repeat`, the replay that takes each tick's minimum.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

#include "firmware/alloc_trap.hpp"
#include "tests/support/alloc_counter.hpp"

#include "CppUTest/TestHarness.h"

namespace {
struct Child {
    int status = 0;
    std::string out, err;
    bool signalled(int sig) const { return WIFSIGNALED(status) && WTERMSIG(status) == sig; }
    bool exited(int code) const { return WIFEXITED(status) && WEXITSTATUS(status) == code; }
};

// build/PROGRAM, found from this runner's own path (build/tests/unit_tests).
std::string programPath(const char* program) {
    char buf[4096];
    const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0) return "build/hexsim";
    std::string p(buf, static_cast<std::size_t>(n));
    p = p.substr(0, p.rfind('/'));  // build/tests
    p = p.substr(0, p.rfind('/'));  // build
    return p + "/" + program;
}

std::string drain(int fd) {
    std::string s;
    char b[4096];
    ssize_t n;
    while ((n = read(fd, b, sizeof b)) > 0) s.append(b, static_cast<std::size_t>(n));
    close(fd);
    return s;
}

// Runs build/PROGRAM with args by posix_spawn; stdout and stderr captured (stderr read after stdout
// closes: the outputs are small). Under `make test ARCH=aarch64` (QEMU_LD_PREFIX set by the runner,
// scripts/aarch64.sh, no binfmt_misc) the aarch64 program is started through qemu-aarch64-static.
Child runProgram(const char* program, const std::vector<std::string>& args) {
    Child c;
    const std::string prog = programPath(program);
    std::vector<std::string> words;
    if (std::getenv("QEMU_LD_PREFIX")) words.push_back("qemu-aarch64-static");
    words.push_back(prog);
    words.insert(words.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(const_cast<char*>(w.c_str()));
    argv.push_back(nullptr);
    int po[2], pe[2];
    if (pipe(po) != 0 || pipe(pe) != 0) FAIL("pipe failed");
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, po[1], 1);
    posix_spawn_file_actions_adddup2(&fa, pe[1], 2);
    posix_spawn_file_actions_addclose(&fa, po[0]);
    posix_spawn_file_actions_addclose(&fa, pe[0]);
    pid_t pid = 0;
    const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    close(po[1]);
    close(pe[1]);
    if (rc != 0) {
        close(po[0]);
        close(pe[0]);
        FAIL((std::string("cannot start ") + argv[0] + ": " + std::strerror(rc)).c_str());
    }
    c.out = drain(po[0]);
    c.err = drain(pe[0]);
    waitpid(pid, &c.status, 0);
    return c;
}
Child runHexsim(const std::vector<std::string>& args) { return runProgram("hexsim", args); }
}  // namespace

TEST_GROUP(AllocTrap) {};

TEST(AllocTrap, OperatorNewAfterInitAbortsWithAMessage) {
    Child c = runHexsim({"ticks", "--hours", "0.001", "--alloc-after-init", "new"});
    CHECK_TEXT(c.signalled(SIGABRT), ("status " + std::to_string(c.status) + " stderr: " + c.err).c_str());
    CHECK_TEXT(c.err.find("alloc trap: heap call after init: operator new(16 bytes) while armed in 'hexsim ticks: tick loop'") !=
                   std::string::npos,
               c.err.c_str());
    CHECK(c.out.find("full tick execution time") == std::string::npos);  // it never got to the report
}

TEST(AllocTrap, MallocAfterInitAbortsWithAMessage) {
    Child c = runHexsim({"ticks", "--hours", "0.001", "--alloc-after-init", "malloc"});
    CHECK_TEXT(c.signalled(SIGABRT), ("status " + std::to_string(c.status) + " stderr: " + c.err).c_str());
    CHECK_TEXT(c.err.find("heap call after init: malloc(16 bytes)") != std::string::npos, c.err.c_str());
}

// 12 simulated minutes (144 000 ticks: the default scenario (623 s) and the start of a second, slews, holds, stow) with
// the trap armed over every tick: the run ends normally and reports zero heap calls.
TEST(AllocTrap, LongRunNeverTripsTheTrap) {
    Child c = runHexsim({"ticks", "--hours", "0.2"});
    CHECK_TEXT(c.exited(0), ("status " + std::to_string(c.status) + " stderr: " + c.err).c_str());
    CHECK_TEXT(c.out.find("armed over 144000 ticks, 0 heap calls, C calls wrapped") != std::string::npos, c.out.c_str());
    CHECK_TEXT(c.out.find("2 repetitions") != std::string::npos, c.out.c_str());
}

// The realistic plant (docs/plant.md) with the wind rising to 28 m/s at 300 s (its gust synthesis
// redrawn inside the loop) and the supervisor's wind stow: 72 000 ticks armed, zero heap calls.
TEST(AllocTrap, RealisticPlantWithWindNeverTripsTheTrap) {
    Child c = runHexsim({"ticks", "--hours", "0.1", "--plant", "host-sim/plants/amiba.plant", "--scenario",
                         "host-sim/scenarios/wind_stow.scn"});
    CHECK_TEXT(c.exited(0), ("status " + std::to_string(c.status) + " stderr: " + c.err).c_str());
    CHECK_TEXT(c.out.find("armed over 72000 ticks, 0 heap calls") != std::string::npos, c.out.c_str());
}

TEST(AllocTrap, BadOptionIsRefusedWithOneLineNamingIt) {
    Child c = runHexsim({"ticks", "--alloc-after-init", "calloc"});
    CHECK(c.exited(2));
    CHECK_TEXT(c.err.find("--alloc-after-init takes new or malloc: 'calloc'") != std::string::npos, c.err.c_str());
}

TEST_GROUP(HexsimTicks) {};

double quantileAfter(const std::string& out, const std::string& line_start, const std::string& key) {
    const std::size_t l = out.find(line_start);
    if (l == std::string::npos) return -1;
    const std::size_t k = out.find(key, l);
    if (k == std::string::npos || k > out.find('\n', l)) return -1;
    return std::stod(out.substr(k + key.size()));
}

// The same ticks twice: the runs agree bit for bit, and each tick's minimum over them is no slower than the
// first run at any quantile (every value is at most that tick's first-run value).
TEST(HexsimTicks, RepeatReplaysTheSameTicksAndTakesEachTicksMinimum) {
    Child c = runHexsim({"ticks", "--hours", "0.01", "--repeat", "2"});
    CHECK_TEXT(c.exited(0), ("status " + std::to_string(c.status) + " stderr: " + c.err).c_str());
    CHECK_TEXT(c.out.find("replayed 2 times, every run the same ticks") != std::string::npos, c.out.c_str());
    for (const char* q : {" p50 ", " p99 ", " p99.9 ", " max "}) {
        const double first = quantileAfter(c.out, "full tick execution time", q);
        const double replay = quantileAfter(c.out, "  per-tick minimum over the runs", q);
        CHECK_TEXT(first > 0 && replay > 0 && replay <= first, (std::string(q) + "\n" + c.out).c_str());
    }
}

TEST(HexsimTicks, BadRepeatIsRefusedWithOneLineNamingIt) {
    Child c = runHexsim({"ticks", "--repeat", "0"});
    CHECK(c.exited(2));
    CHECK_TEXT(c.err.find("--repeat is not an integer in [1, 10]: '0'") != std::string::npos, c.err.c_str());
}

TEST(AllocTrap, PauseDisarmsAndRearms) {
    // In this runner CppUTest's operator new and the counting __wrap_malloc take precedence over the
    // trap's, so arming here is harmless; only the arm / pause bookkeeping is checked.
    CHECK_FALSE(fw::alloc_trap::armed());
    fw::alloc_trap::arm("test");
    CHECK(fw::alloc_trap::armed());
    {
        fw::alloc_trap::Pause p;
        CHECK_FALSE(fw::alloc_trap::armed());
    }
    CHECK(fw::alloc_trap::armed());
    fw::alloc_trap::disarm();
    {
        fw::alloc_trap::Pause p;  // not armed before: stays disarmed after
    }
    CHECK_FALSE(fw::alloc_trap::armed());
}

// The target's loop and trap (fw::AcuProgram, the lifecycle hexacu runs) on the simulated clock: 200
// cycles of the full controller against the simulated CANopen nodes (boot, enable, a preset under way)
// end normally with the trap armed throughout; the same work on any host, however slow.
TEST(AllocTrap, TargetLoopNeverTripsTheTrap) {
    Child c = runHexsim({"rt-check", "1", "--clock", "sim"});
    CHECK_TEXT(c.exited(0), ("status " + std::to_string(c.status) + " stderr: " + c.err).c_str());
    CHECK(c.err.find("heap call after init") == std::string::npos);
    CHECK_TEXT(c.out.find("rt-check: 1.0 s, ") != std::string::npos, c.out.c_str());
    CHECK_TEXT(c.out.find("command 0 submitted") != std::string::npos, c.out.c_str());  // booted and moving
}

// Positive control of the counter the tests use (tests/support/alloc_counter.hpp): it is the trap's,
// and it does see a malloc and an operator new of the tested code.
TEST(AllocTrap, CounterSeesMallocAndNew) {
    testsupport::AllocationScope scope;
    void* volatile p = std::malloc(64);  // volatile: the malloc/free pair is not optimised away
    std::free(p);
    UNSIGNED_LONGS_EQUAL(1, scope.count());
    int* volatile q = new int(3);
    delete q;
    UNSIGNED_LONGS_EQUAL(2, scope.count());
}
