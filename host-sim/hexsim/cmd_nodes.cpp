// hexsim nodes --bus socketcan:CAN0,CAN1 [--config FILE] [--stowed] [--duration S] [--no-hpc]: the simulated CANopen
// nodes (six CiA 402 drives, six CiA 406 encoders, the CiA 401 I/O node) on real SocketCAN, as a
// separate process, and the HPC (safety::Hpc, the code of hexhpc) on sockets of its own, cycling every
// 5 ms on the wall clock; --no-hpc when a real hexhpc runs. The drives honour the I/O node's STO
// output either way. The plants step one 5 ms dt per SYNC received on CAN0: the master's SYNC is the
// simulation's clock. --config: the configured mount (docs/configuration.md: the geometry file's
// joints, the encoders as calibrated, the node ids), as hexsim run and rt-check simulate it.
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>
#include <time.h>

#include "hal/socketcan.hpp"
#include "host-sim/sim/can_nodes.hpp"
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/mount_file.hpp"
#include "kinematics/geometry.hpp"
#include "kinematics/ik.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

int usage(const std::string& why) {
    std::fprintf(stderr, "hexsim nodes: %s (usage: hexsim nodes --help)\n", why.c_str());
    return 2;
}

std::int64_t nowNs() {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

int cmdNodes(int argc, char** argv) {
    std::string bus, config;
    bool stowed = false, hpc_on = true;
    double duration_s = 0;
    for (int a = 0; a < argc; ++a) {
        std::string o = argv[a];
        if (o == "--stowed") { stowed = true; continue; }
        if (o == "--no-hpc") { hpc_on = false; continue; }
        if (a + 1 >= argc) return usage(o + " needs a value");
        std::string v = argv[++a];
        if (o == "--bus") bus = v;
        else if (o == "--config") config = v;
        else if (o == "--duration") {
            char* end = nullptr;
            duration_s = std::strtod(v.c_str(), &end);
            if (*end || !(duration_s > 0)) return usage("--duration is not a positive number: '" + v + "'");
        } else return usage("unknown option '" + o + "'");
    }
    const std::string prefix = "socketcan:";
    if (bus.compare(0, prefix.size(), prefix) != 0) return usage("--bus must be socketcan:CAN0,CAN1, got '" + bus + "'");
    const std::string names = bus.substr(prefix.size());
    const auto comma = names.find(',');
    if (comma == std::string::npos) return usage("--bus needs two interfaces: '" + bus + "'");
    hal::SocketCan can0, can1, hpc0, hpc1;
    if (can0.open(names.substr(0, comma).c_str()) != hal::Status::Ok) return usage(can0.errorText());
    if (can1.open(names.substr(comma + 1).c_str()) != hal::Status::Ok) return usage(can1.errorText());
    if (hpc_on && hpc0.open(names.substr(0, comma).c_str()) != hal::Status::Ok) return usage(hpc0.errorText());
    if (hpc_on && hpc1.open(names.substr(comma + 1).c_str()) != hal::Status::Ok) return usage(hpc1.errorText());

    std::unique_ptr<sim::MountFile> mount;
    if (!config.empty()) {
        mount.reset(new sim::MountFile());
        std::string err;
        if (!sim::loadMountFile(config, *mount, err)) return usage(err);
    }
    kin::Geometry g;
    if (kin::buildGeometry(mount ? mount->geometry : kin::kDefaultGeometry, g) != kin::GeometryError::Ok)
        (void)kin::buildGeometry(kin::kDefaultGeometry, g);  // a loaded geometry was built by loadMountFile
    kin::Pose start;
    if (stowed) start.t = kin::Vec3(0, 0, g.stow_dz);
    kin::LegSet legs;
    kin::inverseKinematics(g, start, legs);
    sim::JackPlantParams pp;
    pp.min_length_m = 2.79;
    std::array<sim::JackPlant, 6> plants;
    safety::HpcScales sc;  // the HPC reads the encoders with the mount's calibration, as the ACU does
    for (int i = 0; i < 6; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        if (mount) {
            pp.main_scale = sc.main[k] = mount->setup.servo.main_scale[k];
            pp.aux_scale = sc.aux[k] = mount->setup.aux_scale[k];
        }
        plants[k] = sim::JackPlant(pp, legs.length[i]);
    }
    std::array<sim::JackPlant*, 6> ptr{};
    for (int i = 0; i < 6; ++i) ptr[static_cast<std::size_t>(i)] = &plants[static_cast<std::size_t>(i)];
    sim::SimMountNodes nodes(ptr, can0, can1, mount ? mount->setup.network.nodes : fw::canopen::NodeIds());
    nodes.wireSto(true);
    sim::SimHpcNode hpc(g, hpc0, hpc1, sc);

    std::signal(SIGTERM, onSignal);
    std::signal(SIGINT, onSignal);
    const std::int64_t t0 = nowNs();
    nodes.powerOn(t0);
    std::printf("hexsim nodes: up on %s %s (%s%s)\n", can0.name(), can1.name(), stowed ? "stowed" : "neutral",
                hpc_on ? ", HPC" : ", no HPC");
    std::fflush(stdout);
    const struct timespec nap = {0, 200000};  // 0.2 ms poll
    std::int64_t hpc_next = t0;
    while (!g_stop) {
        const std::int64_t t = nowNs();
        if (duration_s > 0 && t - t0 > static_cast<std::int64_t>(duration_s * 1e9)) break;
        nodes.process(t, true);
        if (hpc_on && t >= hpc_next) {  // its own 5 ms cycle, not the ACU's SYNC
            hpc.process(t);
            hpc_next += 5'000'000;
            if (hpc_next < t) hpc_next = t + 5'000'000;  // a late wake-up skips whole cycles
        }
        nanosleep(&nap, nullptr);
    }
    std::printf("hexsim nodes: stopped after %llu SYNCs\n", static_cast<unsigned long long>(nodes.syncsSeen()));
    return 0;
}

const sim::CliRegistrar kRegNodes(sim::hexsimCommands(),
                                  {"nodes", cmdNodes, "nodes --bus socketcan:CAN0,CAN1 [--config FILE] [--stowed] [--duration S] [--no-hpc]: simulated CANopen nodes (and the HPC) on SocketCAN"});
}  // namespace
