// fw::AcuProgram: the board of a real-time ACU program on two CAN buses (hexacu on SocketCAN, hexsim
// rt-check on the in-process simulated bus): the CANopen MountNetwork, the controller on its devices,
// the TCS interface, the console log, and the run of the lifecycle (fw::Acu) on absolute 5 ms
// deadlines with the allocation trap armed; the mount it runs is a fw::MountSetup (the configuration's
// geometry, calibration, limits, node ids and site; the built-in mount by default), its correction sets
// come through fw::CorrLoader (the boot set, CORR LOAD). Construct it as a static: it holds the whole
// controller and the correction-set buffers (about 5 MB).
#pragma once
#include "firmware/acu.hpp"
#include "firmware/corr_loader.hpp"
#include "firmware/event_log.hpp"
#include "firmware/rt_thread.hpp"
#include "firmware/mount_config.hpp"
#include "firmware/iers.hpp"
#include "firmware/iers_file.hpp"
#include "firmware/log_writer.hpp"
#include "firmware/tcs/loop_bridge.hpp"
#include "hal/tcp_server.hpp"
#include "kinematics/geometry.hpp"

#include <atomic>

namespace fw {

// Nodes that run in the same process (hexsim rt-check's simulated mount), stepped by the board.
class InProcessNodes {
protected:
    ~InProcessNodes() = default;  // not deleted through a InProcessNodes*: no deleting destructor, no operator delete
public:
    virtual void powerOn(std::int64_t now_ns) = 0;
    virtual void afterTransmit(std::int64_t now_ns) = 0;  // the nodes answer the SYNC just sent
};

struct AcuProgramOptions {
    AcuSequence sequence;
    double duration_s = 0;          // 0: until stopped
    const char* listen = nullptr;   // TCS A.B.C.D:PORT, nullptr: none
    const char* allow = nullptr;    // TCS allowlist, nullptr: loopback only
    RtSettings rt;                  // the loop thread's SCHED_FIFO priority and CPU
    CycleCounters* counters = nullptr;  // per-cycle getrusage of the loop thread (rt-check --counters)
    LogSettings log;                // log files (--log-dir ...): none unless log.dir
};

// The TCS backend of an ACU program, on the TCS thread: CORR LOAD through the loader's worker (started
// and collected here, never in the loop), everything else forwarded to the loop (tcs::BridgeBackend).
class AcuBackend final : public tcs::Backend {
public:
    AcuBackend(tcs::BridgeBackend& base, CorrLoader& loader) : m_base(base), m_loader(loader) {}
    tcs::Exec execute(const tcs::Request& r, char* reply, std::size_t cap) override;
    tcs::Exec forwarded(char* reply, std::size_t cap) override { return m_base.forwarded(reply, cap); }
    bool completed(char* reply, std::size_t cap) override { return m_base.completed(reply, cap); }
    bool backgroundDone(char* reply, std::size_t cap) override { return m_loader.done(reply, cap); }
    void status(tcs::StatusSnapshot& out) override { m_base.status(out); }

private:
    tcs::BridgeBackend& m_base;
    CorrLoader& m_loader;
};

// The loop's end of the TCS (what tcs::LoopPump calls, in the loop): the controller's backend plus the
// CAN buses' states, read only here, in the loop that owns the network.
class NetBackend final : public tcs::Backend {
public:
    NetBackend(tcs::ControllerBackend& base, const Controller& ctrl, const canopen::MountNetwork& net)
        : m_base(base), m_ctrl(ctrl), m_net(net) {}
    tcs::Exec execute(const tcs::Request& r, char* reply, std::size_t cap) override { return m_base.execute(r, reply, cap); }
    // The controller's reply; a RESET refused for the buses names the bus or node ("... : can1 bus off").
    bool completed(char* reply, std::size_t cap) override;
    // The controller's status and the buses' states (can=).
    void status(tcs::StatusSnapshot& out) override;

private:
    tcs::ControllerBackend& m_base;
    const Controller& m_ctrl;
    const canopen::MountNetwork& m_net;
};

// The TCS thread's period: a command waits at most this long (plus the thread's wake-up) before it is
// forwarded, then at most one 5 ms tick until the loop executes it; a reply, this long to be sent.
constexpr std::int64_t kTcsPollNs = 1'000'000;

class AcuProgram final : public AcuBoard {
public:
    AcuProgram(hal::CanBus& can0, hal::CanBus& can1, hal::Clock& clock, hal::CpuTimer& cpu,
               const MountSetup& setup = MountSetup());

    hal::Clock& clock() override { return m_clock; }
    canopen::MountNetwork* network() override { return &m_net; }
    AcuTiming timing() const override { return AcuTiming(); }
    void powerOn(std::int64_t now_ns) override;
    void afterTransmit(std::int64_t now_ns) override;
    const char* busName(int bus) const override { return bus == 0 ? m_can0.name() : m_can1.name(); }
    void setNodes(InProcessNodes* nodes) { m_nodes = nodes; }

    // Checks the address and the allowlist and binds the port, before any bus traffic; false with
    // the reason in why (clients then wait in the listen backlog until the controller runs).
    bool listen(const char* listen, const char* allow, char* why, std::size_t cap);
    // Before run(): the log files under s.dir (false with the reason: exit 2), and the IERS file
    // read at boot (its thread re-reads it when it changes; nullptr: none, DUT1 0 with a warning).
    bool openLogs(const LogSettings& s, char* why, std::size_t cap);
    void setIers(IersFile* iers) { m_iers = iers; }
    // The log thread and, with listen(), the TCS thread (helpers: SCHED_OTHER, off the loop's CPU; the
    // TCS server runs there and talks to the loop through tcs::LoopBridge), then this thread becomes the loop
    // (fw::enterLoopThread: mlockall, SCHED_FIFO opt.rt.priority on CPU opt.rt.cpu, timer slack 1 ns,
    // stack pre-faulted; a refused part is a warning and a line saying so), then the lifecycle until
    // it is Done, the allocation trap armed throughout; prints the closing lines. Returns the
    // lifecycle's exit code (2 when the clock wait failed or a helper thread could not start).
    int run(const AcuProgramOptions& opt, WakeObserver observe = nullptr, void* observe_ctx = nullptr);

    // Correction sets before the loop: the CORR LOAD directory, the state file keeping the active set's
    // path, then the set the state file names or else `boot_set` (nullptr/""; none); false with the
    // reason (FILE:LINE: ...) in why.
    bool setupCorrections(const char* set_dir, const char* state_file, const char* boot_set, char* why, std::size_t cap);
    CorrLoader& corrLoader() { return m_loader; }
    corr::CorrectionBuffer& corrections() { return m_corr; }

    const AcuRunStats& stats() const { return m_stats; }
    const RtState& rtState() const { return m_rt; }
    const tcs::BridgeCounters& bridgeCounters() const { return m_pump.counters(); }
    canopen::MountNetwork& net() { return m_net; }
    Controller& controller() { return m_ctrl; }

private:
    static kin::Geometry built(const kin::GeometryParams& p);
    static Devices devicesOf(canopen::MountNetwork& net, hal::Clock& clock, hal::CpuTimer& cpu);
    void report(int exit_code);
    static void onReply(void* self, std::uint32_t peer, const char* command, const char* reply, std::size_t len);
    static void* tcsMain(void* self);
    void tcsLoop();

    hal::CanBus& m_can0;
    hal::CanBus& m_can1;
    hal::Clock& m_clock;
    InProcessNodes* m_nodes = nullptr;
    kin::Geometry m_geom;
    canopen::MountNetwork m_net;
    Controller m_ctrl;
    tcs::ControllerBackend m_backend;
    NetBackend m_net_backend;             // loop only: what the pump calls
    corr::CorrectionBuffer m_corr;
    char m_set_text[kTargetSetMaxBytes];
    CorrLoader m_loader;
    tcs::LoopBridge m_bridge;
    tcs::BridgeBackend m_bridge_backend;  // TCS thread: the server's end of the bridge
    AcuBackend m_tcs_backend;
    hal::TcpServer m_io;
    tcs::TcsServer m_tcs;                 // TCS thread only
    tcs::LoopPump m_pump;                 // loop only: the loop's end of the bridge
    ThreadHandle m_tcs_thread{};
    std::atomic<bool> m_tcs_run{false};
    bool m_tcs_started = false;
    EventLog m_log;
    LogWriter m_writer;
    EopFeed m_eop_feed;
    IersFile* m_iers = nullptr;
    Acu m_acu;
    AcuRunStats m_stats;
    RtState m_rt;
    bool m_listening = false;
};

}  // namespace fw
