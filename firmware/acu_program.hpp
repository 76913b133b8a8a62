// fw::AcuProgram: the board of a real-time ACU program on two CAN buses (hexacu on SocketCAN, hexsim
// rt-check on the in-process simulated bus): the CANopen MountNetwork, the controller on its devices,
// the TCS interface, the console log, and the run of the lifecycle (fw::Acu) on absolute 5 ms
// deadlines with the allocation trap armed. Construct it as a static: it holds the whole controller.
#pragma once
#include "firmware/acu.hpp"
#include "firmware/event_log.hpp"
#include "firmware/iers.hpp"
#include "firmware/iers_file.hpp"
#include "firmware/log_writer.hpp"
#include "hal/tcp_server.hpp"
#include "kinematics/geometry.hpp"

namespace fw {

// Nodes that run in the same process (hexsim rt-check's simulated mount), stepped by the board.
class InProcessNodes {
public:
    virtual ~InProcessNodes() = default;
    virtual void powerOn(std::int64_t now_ns) = 0;
    virtual void afterTransmit(std::int64_t now_ns) = 0;  // the nodes answer the SYNC just sent
};

struct AcuProgramOptions {
    AcuSequence sequence;
    double duration_s = 0;          // 0: until stopped
    const char* listen = nullptr;   // TCS A.B.C.D:PORT, nullptr: none
    const char* allow = nullptr;    // TCS allowlist, nullptr: loopback only
    LogSettings log;                // log files (--log-dir ...): none unless log.dir
};

class AcuProgram final : public AcuBoard {
public:
    AcuProgram(hal::CanBus& can0, hal::CanBus& can1, hal::Clock& clock, hal::CpuTimer& cpu,
               const canopen::NetworkParams& np = canopen::NetworkParams());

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
    // Real-time set-up (mlockall, SCHED_FIFO 80 when permitted: warnings otherwise), the log thread,
    // then the lifecycle until it is Done, the allocation trap armed throughout; prints the closing
    // lines. Returns the lifecycle's exit code (2 when the clock wait failed).
    int run(const AcuProgramOptions& opt, WakeObserver observe = nullptr, void* observe_ctx = nullptr);

    const AcuRunStats& stats() const { return m_stats; }
    canopen::MountNetwork& net() { return m_net; }
    Controller& controller() { return m_ctrl; }

private:
    static kin::Geometry defaultGeometry();
    static Devices devicesOf(canopen::MountNetwork& net, hal::Clock& clock, hal::CpuTimer& cpu);
    void enterRealTime();
    void report(int exit_code);
    static void onReply(void* self, std::uint32_t peer, const char* command, const char* reply, std::size_t len);

    hal::CanBus& m_can0;
    hal::CanBus& m_can1;
    hal::Clock& m_clock;
    InProcessNodes* m_nodes = nullptr;
    kin::Geometry m_geom;
    canopen::MountNetwork m_net;
    Controller m_ctrl;
    tcs::ControllerBackend m_backend;
    hal::TcpServer m_io;
    tcs::TcsServer m_tcs;
    EventLog m_log;
    LogWriter m_writer;
    EopFeed m_eop_feed;
    IersFile* m_iers = nullptr;
    Acu m_acu;
    AcuRunStats m_stats;
    bool m_listening = false;
};

}  // namespace fw
