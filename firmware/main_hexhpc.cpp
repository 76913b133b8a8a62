// The hexapod computer's program, the independent safety level: `hexhpc [--config FILE] [--bus CAN0,CAN1]
// [--duration S]` runs safety::Hpc every 5 ms on its own clock (CLOCK_MONOTONIC, absolute deadlines)
// and its own two SocketCAN sockets: it listens to both buses, drops the STO output and NMT-stops the
// drives on a trip (docs/safety.md, "Two levels"). `--config` reads the mount's one configuration file
// (the same as hexacu's, through the shared parser fw::MountKeys): interfaces, node ids, geometry,
// encoder calibration, the limits, real-time settings; `--check-config FILE` prints what the HPC takes
// from it. `hexhpc --bench N` times N cycles of the core on synthetic frames of a moving mount (no
// bus). It shares with hexacu the kinematics, the HAL's SocketCAN and clock, the configuration parser,
// the event log and the allocation trap; none of the ACU's controller, supervisor or CANopen code.
#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "firmware/alloc_trap.hpp"
#include "firmware/event_log.hpp"
#include "firmware/mount_keys.hpp"
#include "firmware/rt_thread.hpp"
#include "hal/posix_clock.hpp"
#include "hal/socketcan.hpp"
#include "kinematics/geometry.hpp"
#include "kinematics/mount.hpp"
#include "safety/hpc.hpp"
#include "textio/number.hpp"

namespace {

constexpr const char* kUsage =
    "usage: hexhpc --bus CAN0,CAN1 [--duration S] [--rt-priority N] [--rt-cpu N]\n"
    "       hexhpc --config FILE [--bus CAN0,CAN1] [--duration S] [--rt-priority N] [--rt-cpu N]\n"
    "       hexhpc --check-config FILE\n"
    "       hexhpc [--config FILE] --bench N\n"
    "The HPC: the independent safety level (docs/safety.md). It only stops the mount: the STO output of\n"
    "the I/O node (COB-ID 0x200 + io_node) and NMT Stop of the drives; latched until a RESET through the ACU.\n"
    "  --config FILE        the mount configuration (docs/configuration.md), the same file as hexacu's:\n"
    "                       can0, can1, drive_nodes, encoder_nodes, io_node, geometry_file, main_encoder,\n"
    "                       aux_encoder, leg_range_m, el_min_deg, hexpol_max_deg, ujoint_max_deg,\n"
    "                       rt_priority, rt_cpu; the ACU's other keys are accepted and not used.\n"
    "                       Without it: the built-in geometry, nominal encoders, the bus plan's node ids.\n"
    "  --check-config FILE  print what the HPC takes from FILE (unit, FILE:LINE or default); exit 0 valid,\n"
    "                       2 not (FILE:LINE: reason); no bus is opened\n"
    "  --bus CAN0,CAN1      the two SocketCAN interfaces (drives; aux encoders and I/O node)\n"
    "                       (default: the configuration's can0,can1; required without --config)\n"
    "  --duration S         stop after S seconds (default: until SIGTERM or SIGINT)\n"
    "  --rt-priority N      SCHED_FIFO priority of the cycle, 1..98 (default: rt_priority, else 80)\n"
    "  --rt-cpu N           CPU of the cycle (default: rt_cpu, else the last CPU)\n"
    "  --bench N            N cycles of the core on synthetic frames, no bus: ns per cycle. The frames are\n"
    "                       the built-in mount's (built-in geometry, nominal encoders) at the configured\n"
    "                       node ids, decoded with the configuration's geometry and calibration: a\n"
    "                       configuration of that mount stays clear, one that differs trips (cause shown)\n"
    "  -h, --help           this text\n";
constexpr std::int64_t kCycleNs = 5'000'000;

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

int usage(const char* fmt, const char* v) {
    std::fputs("hexhpc: ", stderr);
    textio::print(stderr, fmt, v);
    std::fprintf(stderr, " (usage: hexhpc --help)\n");
    return 2;
}

kin::Geometry builtinGeometry() {
    kin::Geometry g;
    (void)kin::buildGeometry(kin::kDefaultGeometry, g);  // the built-in geometry builds (kinematics tests)
    return g;
}

// What the HPC runs with: the built-in mount, or what --config gave.
struct HpcSetup {
    fw::MountKeys keys;                       // the file's values (the defaults without --config)
    bool from_file = false;
    kin::GeometryParams geometry = kin::kDefaultGeometry;  // leg range and u-joint limit: the enforced ones
    kin::Geometry built = builtinGeometry();
    safety::HpcLimits limits;
    safety::HpcScales scales;
    safety::HpcNodes nodes;
    fw::RtSettings rt;
};

char g_cfg_text[fw::kConfigMaxBytes];
constexpr std::size_t kGeometryMaxBytes = 65536;  // as hexacu's (fw::kTargetGeometryMaxBytes)
char g_geom_text[kGeometryMaxBytes];

// A node id the HPC itself or the ACU answers on (heartbeat 0x700 + id, state PDO 0x180 + 0x30, reset
// 0x200 + 0x30): a node there would be taken for the HPC or the ACU.
const char* reservedNode(std::uint8_t id) {
    if (id == safety::hpc_bus::kHpcNode) return "the HPC's own (state PDO 0x1B0, reset 0x230, heartbeat 0x730)";
    if (id == safety::hpc_bus::kAcuNode) return "the ACU's (its heartbeat 0x77F is what the HPC watches)";
    return nullptr;
}

bool reservedNodes(const fw::MountKeys& k, char* why, std::size_t cap) {
    struct Use {
        fw::ConfigKey key;
        const std::uint8_t* ids;
        int n;
    };
    const Use uses[] = {{fw::ConfigKey::DriveNodes, k.nodes.drive, kin::kJacks},
                        {fw::ConfigKey::EncoderNodes, k.nodes.encoder, kin::kJacks},
                        {fw::ConfigKey::IoNode, &k.nodes.io, 1},
                        {fw::ConfigKey::SensorNode, &k.nodes.sensor, 1}};
    for (const Use& u : uses)
        for (int i = 0; i < u.n; ++i)
            if (const char* r = reservedNode(u.ids[i])) {
                const int line = k.line[static_cast<int>(u.key)];
                std::snprintf(why, cap, "%s:%d: %s: node id 0x%02x is %s", k.file, line, fw::configKeyName(u.key),
                              static_cast<unsigned>(u.ids[i]), r);
                return false;
            }
    return true;
}

// The HPC's set-up from a configuration file; false with "FILE:LINE: reason" (line 0: the file itself).
bool loadHpcConfig(const char* path, HpcSetup& out, char* why, std::size_t cap) {
    HpcSetup s;
    fw::ConfigError e;
    if (!fw::readMountKeys(path, g_cfg_text, sizeof g_cfg_text, s.keys, e)) {
        fw::configErrorText(path, e, why, cap);
        return false;
    }
    const fw::MountKeys& k = s.keys;
    if (!fw::readKeysGeometry(k, g_geom_text, sizeof g_geom_text, s.geometry, why, cap)) return false;
    fw::MountLimits m;
    if (!fw::mountLimits(k, s.geometry, m, e)) {
        std::snprintf(why, cap, "%s:%d: %s", path, e.line, e.reason);
        return false;
    }
    if (!reservedNodes(k, why, cap)) return false;
    s.geometry.leg_min_m = m.leg_min_m;
    s.geometry.leg_max_m = m.leg_max_m;
    s.geometry.ujoint_max_deg = m.ujoint_max_deg;
    const kin::GeometryError be = kin::buildGeometry(s.geometry, s.built);
    if (be != kin::GeometryError::Ok) {
        std::snprintf(why, cap, "%s: %s", k.geometry_file, kin::geometryErrorText(be));
        return false;
    }
    // The hard envelope is the one the ACU's supervisor enforces from the same keys.
    s.limits.leg_min_m = m.leg_min_m;
    s.limits.leg_max_m = m.leg_max_m;
    s.limits.ujoint_max_rad = m.ujoint_max_deg * kin::kDeg;
    s.limits.el_min_rad = k.el_min_deg * kin::kDeg;
    s.limits.hexpol_max_rad = k.hexpol_max_deg * kin::kDeg;
    s.scales.main = m.main;
    s.scales.aux = m.aux;
    for (std::size_t i = 0; i < kin::kJackCount; ++i) {
        s.nodes.drive[i] = k.nodes.drive[i];
        s.nodes.aux[i] = k.nodes.encoder[i];
    }
    s.nodes.io = k.nodes.io;
    s.rt.priority = k.rt_priority;
    s.rt.cpu = k.rt_cpu;
    s.from_file = true;
    out = s;
    return true;
}

HpcSetup g_setup;

// The core, built once from the set-up (a function-local static: no heap, after the configuration).
safety::Hpc& hpc() {
    static safety::Hpc h(g_setup.built, g_setup.limits, g_setup.scales, g_setup.nodes);
    return h;
}

hal::PosixClock g_clock;
hal::SocketCan g_can0, g_can1;
fw::EventLog g_log("hexhpc: ");


// One cycle on the bus: drain both sockets, the core, its frames out; state changes to the log.
void busCycle(std::int64_t now, safety::HpcState& last_state, int& last_trips) {
    hal::CanRxFrame rx;
    for (int k = 0; k < 512 && g_can0.receive(rx); ++k) hpc().onFrame(safety::hpc_bus::kBusDrives, rx.frame, now);
    for (int k = 0; k < 512 && g_can1.receive(rx); ++k) hpc().onFrame(safety::hpc_bus::kBusSafety, rx.frame, now);
    const safety::Hpc::Output& o = hpc().cycle(now);
    for (int k = 0; k < o.tx_count; ++k) {
        const safety::Hpc::TxFrame& t = o.tx[static_cast<std::size_t>(k)];
        const hal::CanTx r = (t.bus == safety::hpc_bus::kBusDrives ? g_can0 : g_can1).send(t.frame);
        if (r != hal::CanTx::Sent) g_log.post(fw::EventLog::Stream::Err, "send 0x%03X: %s", static_cast<unsigned>(t.frame.cobId()), hal::canTxName(r));
    }
    if (hpc().state() != last_state || (hpc().tripCount() > 0 && last_trips == 0)) {
        const safety::Hpc::Trip& f = hpc().firstTrip();
        if (hpc().state() == safety::HpcState::Tripped)
            g_log.post(fw::EventLog::Stream::Out, "%s -> tripped: %s index %d value %.6g limit %.6g; STO off, NMT Stop",
                       safety::hpcStateName(last_state), safety::hpcCauseName(f.cause), f.index, f.value, f.limit);
        else
            g_log.post(fw::EventLog::Stream::Out, "%s -> %s%s", safety::hpcStateName(last_state),
                       safety::hpcStateName(hpc().state()), o.sto_released ? ": STO released" : "");
        last_state = hpc().state();
    }
    last_trips = hpc().tripCount();
}

int runBus(double duration_s, const fw::RtSettings& rt) {
    // The same placement as the ACU's loop (fw::enterLoopThread): helpers first, so they do not inherit
    // SCHED_FIFO; on the mount hexhpc runs on a CPU or board of its own (docs/safety.md).
    (void)hpc();  // built before the trap is armed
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
    std::int64_t deadline = fw::loopPhaseAtOrAfter(t0);  // clear of the kernel's tick, as the ACU's loop
    std::uint64_t cycles = 0, skipped = 0;
    safety::HpcState last = hpc().state();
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
    const safety::Hpc::Trip& f = hpc().firstTrip();
    std::printf("hexhpc: stopped after %llu cycles (%llu skipped), state %s, first cause %s\n",
                static_cast<unsigned long long>(cycles), static_cast<unsigned long long>(skipped),
                safety::hpcStateName(hpc().state()), safety::hpcCauseName(f.cause));
    return 0;
}

// --bench: the frames of a mount slewing at 0.5 deg/s in El between 40 and 80 deg (aux encoders,
// drives, the ACU's RPDOs, heartbeat, SYNC, I/O node), fed and cycled N times; the cycle alone timed.
void put32(hal::CanFrame& f, int at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) f.data[static_cast<std::size_t>(at + i)] = static_cast<std::uint8_t>(v >> (8 * i));
}

int runBench(long n) {
    const kin::Geometry g = builtinGeometry();
    const hal::EncoderScale aux = hal::auxEncoderScale(), main = hal::mainEncoderScale();
    const fw::MountNodes& nodes = g_setup.keys.nodes;  // the file's ids (the core has its own copy)
    (void)hpc();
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
        hpc().onFrame(1, f, now);
        f.id = 0x080; f.dlc = 0;
        hpc().onFrame(0, f, now);
        hpc().onFrame(1, f, now);
        for (int i = 0; i < 6; ++i) {
            f = hal::CanFrame();
            const std::size_t j = static_cast<std::size_t>(i);
            f.id = 0x200u + nodes.drive[j]; f.dlc = 7;
            hpc().onFrame(0, f, now);
            f.id = 0x180u + nodes.drive[j];
            put32(f, 2, static_cast<std::uint32_t>(main.toCounts(legs.length[static_cast<std::size_t>(i)])));
            hpc().onFrame(0, f, now);
            f = hal::CanFrame();
            f.id = 0x180u + nodes.encoder[j]; f.dlc = 4;
            put32(f, 0, static_cast<std::uint32_t>(aux.toCounts(legs.length[static_cast<std::size_t>(i)])));
            hpc().onFrame(1, f, now);
        }
        f = hal::CanFrame();
        f.id = 0x180u + nodes.io; f.dlc = 4; f.data = {0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0};
        hpc().onFrame(1, f, now);
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        const safety::Hpc::Output& o = hpc().cycle(now);
        clock_gettime(CLOCK_MONOTONIC, &b);
        cost[k] = (b.tv_sec - a.tv_sec) * 1'000'000'000 + (b.tv_nsec - a.tv_nsec);
        if (o.sto_released) ++cleared;
    }
    fw::alloc_trap::disarm();
    std::sort(cost, cost + n);
    textio::print("hexhpc bench: %ld cycles, %ld clear; cycle ns: median %lld, p99 %lld, max %lld; state %s\n", n, cleared,
                static_cast<long long>(cost[n / 2]), static_cast<long long>(cost[(n * 99) / 100]),
                static_cast<long long>(cost[n - 1]), safety::hpcStateName(hpc().state()));
    const safety::Hpc::Trip& f = hpc().firstTrip();
    if (f.cause != safety::HpcCause::None)
        textio::print("hexhpc bench: first cause %s index %d value %.6g limit %.6g\n", safety::hpcCauseName(f.cause), f.index,
                    f.value, f.limit);
    if (hpc().present() != 0) {  // in Waiting a cause holds STO low without latching: name what is present
        textio::print("hexhpc bench: present at the end:");
        for (int c = 1; c < safety::kHpcCauseCount; ++c)
            if (hpc().present() & safety::hpcCauseBit(static_cast<safety::HpcCause>(c)))
                textio::print(" %s", safety::hpcCauseName(static_cast<safety::HpcCause>(c)));
        textio::print("\n");
    }
    if (hpc().hasPose())
        textio::print("hexhpc bench: the HPC's El at the end %.6f deg, the synthetic mount's %.6f deg\n",
                    hpc().angles().el / kin::kDeg, el);
    return hpc().state() == safety::HpcState::Clear ? 0 : 1;
}

// ---- --check-config ----------------------------------------------------------------------------

void showNum(const fw::MountKeys& c, fw::ConfigKey k, double v, const char* unit, const char* note = "") {
    char s[300];
    textio::print("  %-22s %-16.10g %-8s %s%s\n", fw::configKeyName(k), v, unit, fw::keySource(c, k, s, sizeof s), note);
}

void showNodes(const fw::MountKeys& c, fw::ConfigKey k, const std::uint8_t* ids, int n, const char* note) {
    char s[300];
    textio::print("  %-22s", fw::configKeyName(k));
    for (int i = 0; i < n; ++i) textio::print(" 0x%02x", static_cast<unsigned>(ids[i]));
    textio::print("  %s %s\n", note, fw::keySource(c, k, s, sizeof s));
}

int checkConfig(const char* path) {
    char why[600];
    if (!loadHpcConfig(path, g_setup, why, sizeof why)) {
        textio::print(stderr, "hexhpc: %s\n", why);
        return 2;
    }
    const HpcSetup& h = g_setup;
    const fw::MountKeys& c = h.keys;
    const safety::HpcLimits& l = h.limits;
    char s[300];
    textio::print("hexhpc: configuration %s (what the HPC takes from it)\n", path);
    textio::print("CAN\n");
    textio::print("  %-22s %-25s %s  (drives: their TPDOs, the ACU's RPDOs and SYNC; NMT Stop)\n", "can0", c.can0,
                fw::keySource(c, fw::ConfigKey::Can0, s, sizeof s));
    textio::print("  %-22s %-25s %s  (aux encoders, I/O node; STO output, state PDO, heartbeat)\n", "can1", c.can1,
                fw::keySource(c, fw::ConfigKey::Can1, s, sizeof s));
    showNodes(c, fw::ConfigKey::DriveNodes, h.nodes.drive.data(), kin::kJacks, "(can0, jacks 1..6: TPDO 0x180+id, RPDO 0x200+id)");
    showNodes(c, fw::ConfigKey::EncoderNodes, h.nodes.aux.data(), kin::kJacks, "(can1, aux encoders: TPDO 0x180+id)");
    textio::print("  %-22s 0x%02x (can1: inputs TPDO 0x%03x, STO output 0x%03x) %s\n", "io_node", static_cast<unsigned>(h.nodes.io),
                0x180u + h.nodes.io, 0x200u + h.nodes.io, fw::keySource(c, fw::ConfigKey::IoNode, s, sizeof s));
    textio::print("geometry\n");
    textio::print("  %-22s %-25s %s  (checked: parsed and built)\n", "geometry_file", c.geometry_file,
                fw::keySource(c, fw::ConfigKey::GeometryFile, s, sizeof s));
    const kin::Geometry& g = h.built;
    textio::print("    C (%.6f, %.6f, %.6f) m; stow %.4f m; neutral legs %.6f %.6f %.6f %.6f %.6f %.6f m\n", g.c.x(), g.c.y(),
                g.c.z(), h.geometry.stow_length_m, g.neutral_length[0], g.neutral_length[1], g.neutral_length[2],
                g.neutral_length[3], g.neutral_length[4], g.neutral_length[5]);
    textio::print("encoder calibration (length = REF_LENGTH + DIRECTION * (count - REF_COUNT) * RESOLUTION)\n");
    for (int aux = 1; aux >= 0; --aux)
        for (int i = 0; i < kin::kJacks; ++i) {
            const std::size_t k = static_cast<std::size_t>(i);
            const fw::EncoderCalibration& e = aux ? c.aux_enc[k] : c.main_enc[k];
            const hal::EncoderScale& sc = aux ? h.scales.aux[k] : h.scales.main[k];
            textio::print("  %-12s %d  ref %.6f m at count %lld, direction %+d, %.4f nm/count; count 0 = %.6f m  %s:%d\n",
                        aux ? "aux_encoder" : "main_encoder", i + 1, e.ref_length_m, static_cast<long long>(e.ref_count),
                        e.direction, e.resolution_nm, sc.toMetres(0), c.file, aux ? c.aux_line[k] : c.main_line[k]);
        }
    textio::print("  (aux: the HPC's own pose, leg lengths and speeds; main: the main/aux check and the commanded speed)\n");
    textio::print("the hard envelope the HPC trips beyond (the ACU's supervisor enforces the same keys)\n");
    char range[64];
    textio::format(range, sizeof range, "%.4f..%.4f", l.leg_min_m, l.leg_max_m);
    textio::print("  %-22s %-16s %-8s %s  (+-%.1f mm; without the key: the geometry's travel)\n", "leg_range_m", range, "m",
                fw::keySource(c, fw::ConfigKey::LegRange, s, sizeof s), l.leg_tolerance_m * 1e3);
    showNum(c, fw::ConfigKey::ElMin, l.el_min_rad / kin::kDeg, "deg", "  (-5 arcsec)");
    showNum(c, fw::ConfigKey::HexpolMax, l.hexpol_max_rad / kin::kDeg, "deg", "  (+5 arcsec)");
    showNum(c, fw::ConfigKey::UjointMax, l.ujoint_max_rad / kin::kDeg, "deg", "  (+5 arcsec; without the key: the geometry's)");
    textio::print("  fixed (the drive limit 0.020 m/s, not a key): jack speed %.3f m/s, commanded speed %.3f m/s, platform rate\n"
                "  %.2f deg/s, lateral %.0f mm, main/aux %.0f mm; freshness %.0f ms, ACU heartbeat %.0f ms\n",
                l.jack_speed_max_mps, l.command_speed_max_mps, l.platform_speed_max_rad_s / kin::kDeg, l.lateral_max_m * 1e3,
                l.main_aux_max_m * 1e3, l.aux_max_age_s * 1e3, l.acu_heartbeat_timeout_s * 1e3);
    textio::print("real time\n");
    showNum(c, fw::ConfigKey::RtPriority, h.rt.priority, "", "  (SCHED_FIFO of the 5 ms cycle)");
    showNum(c, fw::ConfigKey::RtCpu, h.rt.cpu, "", h.rt.cpu < 0 ? "  (the last CPU)" : "");
    std::printf("not used by the HPC (the ACU's):");
    const fw::ConfigKey acu[] = {fw::ConfigKey::SiteLat, fw::ConfigKey::SiteLon, fw::ConfigKey::SiteHeight,
                                 fw::ConfigKey::WeatherTemp, fw::ConfigKey::WeatherPressure, fw::ConfigKey::WeatherHumidity,
                                 fw::ConfigKey::SensorNode, fw::ConfigKey::LegSpeed, fw::ConfigKey::LegAccel,
                                 fw::ConfigKey::CorrectionsFile, fw::ConfigKey::SetDir, fw::ConfigKey::IersFile,
                                 fw::ConfigKey::TcsListen, fw::ConfigKey::TcsAllow, fw::ConfigKey::LogDir,
                                 fw::ConfigKey::LogMaxBytes, fw::ConfigKey::Sequence, fw::ConfigKey::Duration};
    int col = 33;
    for (fw::ConfigKey k : acu) {
        const int w = static_cast<int>(std::strlen(fw::configKeyName(k))) + 1;
        if (col + w > 100) {
            std::printf("\n ");
            col = 1;
        }
        std::printf(" %s", fw::configKeyName(k));
        col += w;
    }
    std::printf("\nhexhpc: %s is valid for the HPC\n", path);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    const char* bus = nullptr;
    const char* config = nullptr;
    double duration_s = 0;
    long bench = 0;
    bool have_priority = false, have_cpu = false;
    int priority = 0, cpu = 0;
    for (int i = 1; i < argc; ++i) {
        const char* o = argv[i];
        if (!std::strcmp(o, "-h") || !std::strcmp(o, "--help")) {
            std::fputs(kUsage, stdout);
            return 0;
        }
        bool known = false;
        for (const char* k : {"--bus", "--duration", "--bench", "--config", "--check-config", "--rt-priority", "--rt-cpu"})
            known = known || !std::strcmp(o, k);
        if (!known) return usage("unknown option '%s'", o);
        if (i + 1 >= argc) return usage("option needs a value: %s", o);
        const char* v = argv[++i];
        char* end = nullptr;
        char why[160];
        if (!std::strcmp(o, "--check-config")) {
            return checkConfig(v);
        } else if (!std::strcmp(o, "--config")) {
            config = v;
        } else if (!std::strcmp(o, "--bus")) {
            bus = v;
        } else if (!std::strcmp(o, "--duration")) {
            if (!textio::parseDouble(v, duration_s) || !(duration_s > 0)) return usage("--duration is not a positive number: '%s'", v);
        } else if (!std::strcmp(o, "--rt-priority")) {
            if (!fw::parseRtPriority(v, priority, why, sizeof why)) return usage("--rt-priority: %s", why);
            have_priority = true;
        } else if (!std::strcmp(o, "--rt-cpu")) {
            if (!fw::parseRtCpu(v, cpu, why, sizeof why)) return usage("--rt-cpu: %s", why);
            have_cpu = true;
        } else {
            bench = std::strtol(v, &end, 10);
            if (*end || bench < 1 || bench > 200000) return usage("--bench needs a cycle count 1..200000, got '%s'", v);
        }
    }
    char why[600];
    if (config && !loadHpcConfig(config, g_setup, why, sizeof why)) {
        std::fprintf(stderr, "hexhpc: %s\n", why);
        return 2;
    }
    if (bench > 0) return runBench(bench);
    char pair[40];
    if (!bus && config) {
        std::snprintf(pair, sizeof pair, "%s,%s", g_setup.keys.can0, g_setup.keys.can1);
        bus = pair;
    }
    if (!bus) return usage("--bus CAN0,CAN1 is required%s", " (or --config FILE)");
    fw::RtSettings rt = g_setup.rt;
    if (have_priority) rt.priority = priority;
    if (have_cpu) rt.cpu = cpu;
    const hal::Status bs = hal::openBusPair(bus, g_can0, g_can1, why, sizeof why);
    if (bs == hal::Status::NotReady) {  // not a usage error: the interface may come up later
        std::fprintf(stderr, "hexhpc: %s (exit 5)\n", why);
        return 5;
    }
    if (bs != hal::Status::Ok) return usage("%s", why);
    return runBus(duration_s, rt);
}
