// One full controller tick (every task due: servo, safety, comms with an empty queue, telemetry at
// 10 Hz, slow at 1 Hz) on the simulated board's devices, timed alone (the plant runs outside the timed
// region; manual time = the scheduler's own measurement of Controller::runTick); the
// ICD parser on typical command lines; the CANopen PDO encode / decode of one 5 ms cycle.
#include <benchmark/benchmark.h>

#include <array>
#include <cstring>

#include "firmware/canopen/pdo.hpp"
#include "firmware/tcs/icd.hpp"
#include "host-sim/sim/sim_board.hpp"

namespace {

fw::Command presetCmd(double az_deg, double el_deg, double hp_deg) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = az_deg * kin::kDeg;
    c.el = el_deg * kin::kDeg;
    c.hexpol = hp_deg * kin::kDeg;
    return c;
}

enum class TickCase { Hold, Slew, Track };

// Each iteration: one controller tick on the board's devices, timed by the scheduler itself
// (SchedulerStats::last_tick_exec_ns, CLOCK_MONOTONIC around all tasks: preemption by other processes
// counts); then, outside the timed region, the plants integrate over the tick and the simulated clock
// advances (what SimBoard::step does, without its truth FK). CLOCK_THREAD_CPUTIME_ID was tried and
// dropped: on this VM its read is a system call of about 2 us, more than a third of the tick.
void tickBench(benchmark::State& state, TickCase what) {
    sim::SimConfig cfg;
    cfg.start_stowed = false;
    cfg.real_cpu_timer = true;
    sim::SimBoard b(cfg);
    if (!b.init()) {
        state.SkipWithError("SimBoard init failed");
        return;
    }
    fw::Controller& ctrl = b.controller();
    const fw::Command targets[2] = {presetCmd(120, 45, 0), presetCmd(300, 75, 20)};
    int next = 0;
    if (what == TickCase::Track) {
        fw::Command c;  // track30's star (host-sim/scenarios/track30.scn): El 57..63 deg for 30 min
        c.kind = fw::Command::Kind::TrackRaDec;
        c.ra = 165 * kin::kDeg;
        c.dec = 0;
        c.pol = fw::PolMode::SkypolConst;
        c.pol_value = 173.3 * kin::kDeg;
        ctrl.submit(c);
        for (int k = 0; k < 200 * 200 && !(ctrl.modes().mode() == fw::Mode::Track && !ctrl.modes().joining()); ++k) b.step();
    } else {
        ctrl.submit(presetCmd(30, 80, 0));
        for (int k = 0; k < 200 * 200 && (ctrl.modes().moving() || ctrl.commandPending()); ++k) b.step();
    }
    fw::TelemetryRecord rec;
    std::uint32_t tick = b.tick();
    double worst = 0;
    for (auto _ : state) {
        if (what == TickCase::Slew && !(ctrl.modes().moving() || ctrl.commandPending())) ctrl.submit(targets[next++ % 2]);
        ctrl.runTick(tick++);
        const double ns = static_cast<double>(ctrl.scheduler().stats().last_tick_exec_ns);
        for (auto& p : b.plants()) p.step();
        b.clock().advance(fw::kTickNs);
        if (ns > worst) worst = ns;
        state.SetIterationTime(ns * 1e-9);
        while (ctrl.telemetry().pop(rec)) {
        }
    }
    state.counters["worst_us"] = worst / 1e3;
}

void BM_FullTickHold(benchmark::State& s) { tickBench(s, TickCase::Hold); }
void BM_FullTickSlew(benchmark::State& s) { tickBench(s, TickCase::Slew); }
void BM_FullTickTrack(benchmark::State& s) { tickBench(s, TickCase::Track); }
BENCHMARK(BM_FullTickHold)->UseManualTime();
BENCHMARK(BM_FullTickSlew)->UseManualTime();
BENCHMARK(BM_FullTickTrack)->UseManualTime();

// The ICD parser over a mix of the commands a TCS sends (one line per iteration, cycling).
void BM_IcdParseLine(benchmark::State& state) {
    static const char* const lines[] = {
        "PRESET 120.5 45.25 -10",
        "TRACK RADEC 16.35 21.5 PM 12.5 -3.25 SKYPOL 173.3",
        "STATUS",
        "OFFSET 30.5 -12.25",
        "PROTRACK APPEND 946728000.125 120.5 60.25 0",
        "CORR REFRACTION ON",
    };
    constexpr int kN = sizeof lines / sizeof lines[0];
    std::size_t len[kN];
    for (int i = 0; i < kN; ++i) len[i] = std::strlen(lines[i]);
    fw::tcs::Request req;
    fw::tcs::ParseError err;
    int i = 0, ok = 0;
    for (auto _ : state) {
        ok += fw::tcs::parseLine(lines[i], len[i], req, err);
        benchmark::DoNotOptimize(req);
        i = i + 1 == kN ? 0 : i + 1;
    }
    state.counters["accepted_fraction"] = static_cast<double>(ok) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_IcdParseLine);

// One 5 ms cycle of PDO traffic on the master side: encode 6 drive RPDOs, decode 6 drive TPDOs,
// 6 aux-encoder TPDOs and the I/O node's TPDO (frames prepared by the node side beforehand).
void BM_CanPdoCycle(benchmark::State& state) {
    using namespace fw::canopen;
    std::array<hal::CanFrame, 6> drive_tpdo, enc_tpdo;
    for (int i = 0; i < 6; ++i) {
        DriveTpdo t;
        t.statusword = 0x1237;
        t.position = 12'000'000 + 1000 * i;
        t.mode_display = kModeCsv;
        drive_tpdo[static_cast<std::size_t>(i)] = encodeDriveTpdo(static_cast<std::uint8_t>(1 + i), t);
        enc_tpdo[static_cast<std::size_t>(i)] = encodeEncoderTpdo(static_cast<std::uint8_t>(0x11 + i), 11'000'000u + 7u * i);
    }
    hal::LimitSnapshot ls{};
    const hal::CanFrame io = encodeIoTpdo(0x20, ls);
    std::array<hal::CanFrame, 6> rpdo;
    std::int32_t v = 0;
    for (auto _ : state) {
        int good = 0;
        for (int i = 0; i < 6; ++i) {
            DriveRpdo r;
            r.controlword = 0x000F;
            r.target_velocity = v + 100 * i;
            rpdo[static_cast<std::size_t>(i)] = encodeDriveRpdo(static_cast<std::uint8_t>(1 + i), r);
            DriveTpdo t;
            good += decodeDriveTpdo(drive_tpdo[static_cast<std::size_t>(i)], t);
            benchmark::DoNotOptimize(t);
            std::uint32_t pos = 0;
            good += decodeEncoderTpdo(enc_tpdo[static_cast<std::size_t>(i)], pos);
            benchmark::DoNotOptimize(pos);
        }
        hal::LimitSnapshot s;
        good += decodeIoTpdo(io, s);
        benchmark::DoNotOptimize(s);
        benchmark::DoNotOptimize(rpdo);
        benchmark::DoNotOptimize(good);
        ++v;
    }
}
BENCHMARK(BM_CanPdoCycle);

}  // namespace
