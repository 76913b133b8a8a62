// The hexapod computer's program, the independent safety level: `hexhpc --bus CAN0,CAN1 [--duration S]`
// runs safety::Hpc every 5 ms on its own clock (CLOCK_MONOTONIC, absolute deadlines) and its own two
// SocketCAN sockets: it listens to both buses, drops the STO output and NMT-stops the drives on a trip
// (docs/safety.md, "Two levels"). `hexhpc --bench N` times N cycles of the core on synthetic frames of
// a moving mount (no bus). It shares with hexacu the kinematics, the HAL's SocketCAN and clock, the
// event log and the allocation trap; none of the ACU's controller, supervisor or CANopen code.
#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "firmware/alloc_trap.hpp"
#include "firmware/event_log.hpp"
#include "firmware/rt_thread.hpp"
#include "hal/posix_clock.hpp"
#include "hal/socketcan.hpp"
#include "kinematics/mount.hpp"
#include "safety/hpc.hpp"
#include "textio/number.hpp"

namespace {

constexpr const char* kUsage =
    "usage: hexhpc --bus CAN0,CAN1 [--duration S]\n"
    "       hexhpc --bench N   (N cycles of the core on synthetic frames, no bus: ns per cycle)\n"
    "The HPC: the independent safety level (docs/safety.md). It only stops the mount: the STO output of\n"
    "the I/O node (COB-ID 0x220) and NMT Stop of the drives; latched until a RESET through the ACU.\n";
constexpr std::int64_t kCycleNs = 5'000'000;

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

int usage(const char* fmt, const char* v) {
    std::fputs("hexhpc: ", stderr);
    textio::print(stderr, fmt, v);
    std::fprintf(stderr, " (usage: hexhpc --help)\n");
    return 2;
}

kin::Geometry geometry() {
    kin::Geometry g;
    (void)kin::buildGeometry(kin::kDefaultGeometry, g);  // the built-in geometry builds (kinematics tests)
    return g;
}

hal::PosixClock g_clock;
hal::SocketCan g_can0, g_can1;
fw::EventLog g_log("hexhpc: ");
safety::Hpc g_hpc(geometry());


// One cycle on the bus: drain both sockets, the core, its frames out; state changes to the log.
void busCycle(std::int64_t now, safety::HpcState& last_state, int& last_trips) {
    hal::CanRxFrame rx;
    for (int k = 0; k < 512 && g_can0.receive(rx); ++k) g_hpc.onFrame(safety::hpc_bus::kBusDrives, rx.frame, now);
    for (int k = 0; k < 512 && g_can1.receive(rx); ++k) g_hpc.onFrame(safety::hpc_bus::kBusSafety, rx.frame, now);
    const safety::Hpc::Output& o = g_hpc.cycle(now);
    for (int k = 0; k < o.tx_count; ++k) {
        const safety::Hpc::TxFrame& t = o.tx[static_cast<std::size_t>(k)];
        const hal::CanTx r = (t.bus == safety::hpc_bus::kBusDrives ? g_can0 : g_can1).send(t.frame);
        if (r != hal::CanTx::Sent) g_log.post(fw::EventLog::Stream::Err, "send 0x%03X: %s", static_cast<unsigned>(t.frame.cobId()), hal::canTxName(r));
    }
    if (g_hpc.state() != last_state || (g_hpc.tripCount() > 0 && last_trips == 0)) {
        const safety::Hpc::Trip& f = g_hpc.firstTrip();
        if (g_hpc.state() == safety::HpcState::Tripped)
            g_log.post(fw::EventLog::Stream::Out, "%s -> tripped: %s index %d value %.6g limit %.6g; STO off, NMT Stop",
                       safety::hpcStateName(last_state), safety::hpcCauseName(f.cause), f.index, f.value, f.limit);
        else
            g_log.post(fw::EventLog::Stream::Out, "%s -> %s%s", safety::hpcStateName(last_state),
                       safety::hpcStateName(g_hpc.state()), o.sto_released ? ": STO released" : "");
        last_state = g_hpc.state();
    }
    last_trips = g_hpc.tripCount();
}

int runBus(double duration_s) {
    // The same placement as the ACU's loop (fw::enterLoopThread): helpers first, so they do not inherit
    // SCHED_FIFO; on the mount hexhpc runs on a CPU or board of its own (docs/safety.md).
    const fw::RtSettings rt;
    char why[160];
    if (!g_log.startThread(rt, why, sizeof why)) {
        std::fprintf(stderr, "hexhpc: %s\n", why);
        return 1;
    }
    const fw::RtState st = fw::enterLoopThread(rt);
    fw::printRtWarnings(st, "hexhpc: ");
    std::signal(SIGTERM, onSignal);
    std::signal(SIGINT, onSignal);
    std::printf("hexhpc: up on %s %s, cycle 5 ms\n", g_can0.name(), g_can1.name());
    std::fflush(stdout);
    const std::int64_t t0 = g_clock.monotonicNs();
    std::int64_t deadline = t0;
    std::uint64_t cycles = 0, skipped = 0;
    safety::HpcState last = g_hpc.state();
    int trips = 0;
    fw::alloc_trap::arm("hexhpc loop");
    while (!g_stop) {
        if (g_clock.waitUntil(deadline) != hal::Status::Ok) break;
        const std::int64_t now = g_clock.monotonicNs();
        if (duration_s > 0 && now - t0 > static_cast<std::int64_t>(duration_s * 1e9)) break;
        busCycle(now, last, trips);
        ++cycles;
        deadline += kCycleNs;
        if (deadline <= now) {  // late: whole periods skipped, never a burst
            const std::int64_t behind = (now - deadline) / kCycleNs + 1;
            skipped += static_cast<std::uint64_t>(behind);
            deadline += behind * kCycleNs;
        }
    }
    fw::alloc_trap::disarm();
    g_log.stop();
    const safety::Hpc::Trip& f = g_hpc.firstTrip();
    std::printf("hexhpc: stopped after %llu cycles (%llu skipped), state %s, first cause %s\n",
                static_cast<unsigned long long>(cycles), static_cast<unsigned long long>(skipped),
                safety::hpcStateName(g_hpc.state()), safety::hpcCauseName(f.cause));
    return 0;
}

// --bench: the frames of a mount slewing at 0.5 deg/s in El between 40 and 80 deg (aux encoders,
// drives, the ACU's RPDOs, heartbeat, SYNC, I/O node), fed and cycled N times; the cycle alone timed.
void put32(hal::CanFrame& f, int at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) f.data[static_cast<std::size_t>(at + i)] = static_cast<std::uint8_t>(v >> (8 * i));
}

int runBench(long n) {
    const kin::Geometry g = geometry();
    const hal::EncoderScale aux = hal::auxEncoderScale(), main = hal::mainEncoderScale();
    static std::int64_t cost[200000];
    if (n > 200000) n = 200000;
    double el = 40.0, dir = 1.0;
    std::int64_t now = 1'000'000'000;
    long cleared = 0;
    fw::alloc_trap::arm("hexhpc bench");
    for (long k = 0; k < n; ++k) {
        now += kCycleNs;
        el += dir * 0.5 * 0.005;
        if (el > 80.0 || el < 40.0) dir = -dir;
        kin::LegSet legs;
        kin::inverseKinematics(g, kin::poseFromMount(g, kin::MountAngles{0.3, el * kin::kDeg, 0.0}), legs);
        hal::CanFrame f;
        f.id = 0x77F; f.dlc = 1; f.data[0] = 5;
        g_hpc.onFrame(1, f, now);
        f.id = 0x080; f.dlc = 0;
        g_hpc.onFrame(0, f, now);
        g_hpc.onFrame(1, f, now);
        for (int i = 0; i < 6; ++i) {
            f = hal::CanFrame();
            f.id = 0x201u + static_cast<std::uint32_t>(i); f.dlc = 7;
            g_hpc.onFrame(0, f, now);
            f.id = 0x181u + static_cast<std::uint32_t>(i);
            put32(f, 2, static_cast<std::uint32_t>(main.toCounts(legs.length[static_cast<std::size_t>(i)])));
            g_hpc.onFrame(0, f, now);
            f = hal::CanFrame();
            f.id = 0x191u + static_cast<std::uint32_t>(i); f.dlc = 4;
            put32(f, 0, static_cast<std::uint32_t>(aux.toCounts(legs.length[static_cast<std::size_t>(i)])));
            g_hpc.onFrame(1, f, now);
        }
        f = hal::CanFrame();
        f.id = 0x1A0; f.dlc = 4; f.data = {0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0};
        g_hpc.onFrame(1, f, now);
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        const safety::Hpc::Output& o = g_hpc.cycle(now);
        clock_gettime(CLOCK_MONOTONIC, &b);
        cost[k] = (b.tv_sec - a.tv_sec) * 1'000'000'000 + (b.tv_nsec - a.tv_nsec);
        if (o.sto_released) ++cleared;
    }
    fw::alloc_trap::disarm();
    std::sort(cost, cost + n);
    std::printf("hexhpc bench: %ld cycles, %ld clear; cycle ns: median %lld, p99 %lld, max %lld; state %s\n", n, cleared,
                static_cast<long long>(cost[n / 2]), static_cast<long long>(cost[(n * 99) / 100]),
                static_cast<long long>(cost[n - 1]), safety::hpcStateName(g_hpc.state()));
    return g_hpc.state() == safety::HpcState::Clear ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    const char* bus = nullptr;
    double duration_s = 0;
    long bench = 0;
    for (int i = 1; i < argc; ++i) {
        const char* o = argv[i];
        if (!std::strcmp(o, "-h") || !std::strcmp(o, "--help")) {
            std::fputs(kUsage, stdout);
            return 0;
        }
        if (std::strcmp(o, "--bus") && std::strcmp(o, "--duration") && std::strcmp(o, "--bench"))
            return usage("unknown option '%s'", o);
        if (i + 1 >= argc) return usage("option needs a value: %s", o);
        const char* v = argv[++i];
        char* end = nullptr;
        if (!std::strcmp(o, "--bus")) {
            bus = v;
        } else if (!std::strcmp(o, "--duration")) {
            if (!textio::parseDouble(v, duration_s) || !(duration_s > 0)) return usage("--duration is not a positive number: '%s'", v);
        } else {
            bench = std::strtol(v, &end, 10);
            if (*end || bench < 1 || bench > 200000) return usage("--bench needs a cycle count 1..200000, got '%s'", v);
        }
    }
    if (bench > 0) return runBench(bench);
    if (!bus) return usage("--bus CAN0,CAN1 is required%s", "");
    char why[256];
    if (!hal::openBusPair(bus, g_can0, g_can1, why, sizeof why)) return usage("%s", why);
    return runBus(duration_s);
}
