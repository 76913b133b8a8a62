// fw::Acu: the one application lifecycle of the ACU (docs/architecture.md): boot the field-bus
// nodes, settle, then every 5 ms cycle receive (bus poll) -> TCS -> controller tick -> transmit (bus
// cycle), and a controlled stop. hexacu, hexsim rt-check, hexsim serve and the simulation's board
// (host-sim/sim/sim_board.cpp, over host-sim/sim/can_nodes.hpp's SimCanopenLink) all run it; they
// differ only in the board they hand it (fw::AcuBoard: devices, bus, clock, timing, hooks).
#pragma once
#include <csignal>
#include <cstdint>
#include "firmware/canopen/mount_network.hpp"
#include "firmware/controller.hpp"
#include "firmware/event_log.hpp"
#include "firmware/rt_thread.hpp"
#include "firmware/iers.hpp"
#include "firmware/log_writer.hpp"
#include "firmware/scheduler.hpp"
#include "firmware/tcs/controller_backend.hpp"
#include "firmware/tcs/tcs_server.hpp"
#include "hal/clock.hpp"

namespace fw {

// When the lifecycle moves on, in 5 ms cycles. A real bus's controller init (cold FK, drive enable)
// may overrun its cycle, so it comes first and readings settle after it; in lock-step nothing
// overruns, and the init waits until every driver holds a first PDO.
struct AcuTiming {
    std::uint32_t min_boot_cycles = 2;    // boot counts as done only after this many cycles
    std::int64_t boot_timeout_ns = 5'000'000'000;  // 0: none (the board bounds the boot)
    std::uint32_t init_cycle = 0;         // controller init in this cycle after the boot-done one (0: that one)
    std::uint32_t run_cycle = 2;          // first controller tick in the cycle after this one (>= init_cycle)
    std::uint32_t stop_cycles = 4;        // quick-stop cycles before the NMT stop of every node
    // With an HPC fitted the boot waits this long after the nodes for its state to say clear; then the
    // init goes on without enabling the drives (the supervisor latches Hpc until an operator RESET).
    std::int64_t hpc_wait_ns = 1'000'000'000;
};

// Timing of a lock-step board (host-sim): no boot limit of its own, init once the first PDOs are in.
constexpr AcuTiming lockstepTiming(bool has_bus) {
    AcuTiming t;
    t.min_boot_cycles = 0;
    t.boot_timeout_ns = 0;
    t.init_cycle = has_bus ? 3 : 0;
    t.run_cycle = t.init_cycle;
    return t;
}

// What a board hands the lifecycle. `network` nullptr: devices wired directly (boot is done at once).
class AcuBoard {
protected:
    ~AcuBoard() = default;  // not deleted through a AcuBoard*: no deleting destructor, no operator delete
public:
    virtual hal::Clock& clock() = 0;
    virtual canopen::MountNetwork* network() = 0;
    virtual AcuTiming timing() const = 0;
    // The nodes are powered (simulated nodes answer from now on).
    virtual void powerOn(std::int64_t /*now_ns*/) {}
    // After the bus cycle (and once after the boot's first requests): simulated nodes answer.
    virtual void afterTransmit(std::int64_t /*now_ns*/) {}
    // Interface names of bus 0 and 1, for the log.
    virtual const char* busName(int bus) const { return bus == 0 ? "can0" : "can1"; }
};

// The operator's command sequence of hexacu and hexsim rt-check (--sequence), one step at a time.
struct AcuSequence {
    static constexpr int kMaxSteps = 16;
    Command steps[kMaxSteps];
    int count = 0;
    // "preset:AZ:EL:HP,stow,stop" (degrees): false on a bad or a 17th step (nothing appended then).
    bool parse(const char* text);
};

// Exit codes of the application (hexacu's). A node lost while running ends nothing: the supervisor
// latches it (the mount stops) and the operator's RESET boots the node again (docs/can.md, "Ride-through").
enum class AcuExit : int { Done = 0, BootFailed = 4 };

class Acu {
public:
    enum class Phase : std::uint8_t { Boot, Settle, Running, Stopping, Done };

    Acu(AcuBoard& board, Controller* ctrl);
    Acu(const Acu&) = delete;
    Acu& operator=(const Acu&) = delete;

    // Optional parts, before start(): the TCS (the server, or the loop's end of the bridge to the server's
    // thread; its backend must be the one of ctrl), a console log,
    // an operator sequence (control goes to the TCS once it is done), an end time (0: none).
    void attachTcs(tcs::ControllerBackend* backend, tcs::LoopPort* server);
    void attachLog(EventLog* log) { m_log = log; }
    // The log files (telemetry records pushed at 10 Hz; needs the backend of attachTcs, the server
    // may be nullptr) and the IERS rows from the thread that reads the file (applied at 1 Hz).
    void attachRecorder(LogWriter* rec) { m_rec = rec; }
    void attachEop(EopFeed* feed) { m_eop = feed; }
    // The real-time run skipped deadlines (logged as a slip of the loop).
    void noteMissed(std::uint32_t periods) { m_missed += periods; }
    EopState eopState() const { return m_eop_state; }
    void setSequence(const AcuSequence& s) { m_seq = s; }
    void setEnd(std::int64_t end_ns) { m_end_ns = end_ns; }

    void start(std::int64_t now_ns);
    // A board that skips boot and init (tests of an uninitialised controller): ticks from the next cycle.
    void startWithoutInit(std::int64_t now_ns);
    // One cycle = receive, advance, transmit. Lock-step boards call the three stages themselves.
    void cycle(std::int64_t now_ns);
    void receive(std::int64_t now_ns);
    void advance(std::int64_t now_ns);
    void transmit(std::int64_t now_ns);
    // Controlled stop from outside the loop's logic (a signal, the end of a run).
    void requestStop();

    Phase phase() const { return m_phase; }
    bool failed() const { return m_exit != AcuExit::Done; }
    int exitCode() const { return static_cast<int>(m_exit); }
    std::uint64_t cycles() const { return m_cycles; }
    std::uint32_t ticks() const { return m_tick; }
    std::int64_t startNs() const { return m_t0; }

private:
    void advanceBoot(std::int64_t now);
    void advanceSettle(std::int64_t now);
    void advanceRunning(std::int64_t now);
    void advanceStopping();
    void serveTcs(std::int64_t now);
    void stepSequence(std::int64_t now);
    void fail(AcuExit why, const char* what);
    void logFaults();
    void logBusEvents();
    void applyEop(std::int64_t utc_ns);
    void logTimeAndModes();
    void logTiming();
    double sinceStart(std::int64_t now) const { return static_cast<double>(now - m_t0) / 1e9; }

    AcuBoard& m_board;
    Controller* m_ctrl;
    canopen::MountNetwork* m_net;
    AcuTiming m_timing;
    tcs::ControllerBackend* m_backend = nullptr;
    tcs::LoopPort* m_tcs = nullptr;
    EventLog* m_log = nullptr;
    LogWriter* m_rec = nullptr;
    EopFeed* m_eop = nullptr;
    EopWindow m_eop_win;
    EopState m_eop_state = EopState::None;
    bool m_eop_shown = false;
    Mode m_mode_seen = Mode::Idle;
    ModeEvent m_event_seen = ModeEvent::None;
    std::int64_t m_event_utc_seen = 0;
    std::uint32_t m_steps_seen = 0;
    bool m_catching_seen = false;
    std::uint32_t m_rec_tick = 0;  // of the last record logged (0: none yet)
    std::uint32_t m_missed = 0, m_missed_seen = 0, m_overruns_seen = 0, m_slips_seen = 0;
    AcuSequence m_seq;
    Phase m_phase = Phase::Boot;
    AcuExit m_exit = AcuExit::Done;
    std::int64_t m_t0 = 0, m_end_ns = 0, m_boot_done_ns = 0;
    std::int64_t m_nodes_done_ns = -1;  // every node operational (the HPC wait starts)
    std::uint8_t m_hpc_logged = 0xFF;   // the HPC state and cause last logged
    std::uint64_t m_cycles = 0;
    std::uint32_t m_settle = 0, m_stop = 0, m_tick = 0;
    int m_step = 0;
    bool m_step_started = false, m_result_shown = false;
    bool m_handover_sent = false, m_handover_shown = false;
    int m_faults_shown = 0;
};

// The real-time run of a lifecycle: absolute 5 ms deadlines on the board's clock (clock_nanosleep on
// the target); a wake-up k >= 1 periods late skips k deadlines (counted) to stay on the grid.
struct AcuRunStats {
    std::uint64_t cycles = 0;
    std::uint32_t missed = 0;         // deadlines skipped
    std::uint32_t late_wakeups = 0;   // wake-ups that skipped at least one
    std::uint64_t overdue = 0;        // cycles that ended after the next deadline
    std::int64_t max_wake_latency_ns = 0;
    std::int64_t max_cycle_ns = 0;
};
// Called after every cycle with its wake-up latency (the rt-check histogram); may be nullptr.
using WakeObserver = void (*)(void* ctx, std::int64_t latency_ns, std::int64_t cycle_ns);
// Runs until the lifecycle is Done (or the wait fails: false). counters (may be nullptr): the loop
// thread's getrusage at each wake-up and each cycle's end. stop (may be nullptr): set by a signal
// handler (SIGTERM, SIGINT); read once a cycle, it stops the ACU as the end of --duration does.
bool runRealTime(Acu& acu, hal::Clock& clock, AcuRunStats& stats, WakeObserver observe = nullptr,
                 void* observe_ctx = nullptr, CycleCounters* counters = nullptr,
                 const volatile std::sig_atomic_t* stop = nullptr);

}  // namespace fw
