// sim::SimHpcNode: the hexapod computer (safety::Hpc, the same code as build/hexhpc) as a separate node
// on the simulated buses, with its own endpoint on each; and sim::RunawayDrive, the fault campaign's
// servo bug between the ACU's controller and its drive driver (docs/faults.md, "ACU rows").
#pragma once
#include <cstdint>
#include <optional>
#include "hal/can.hpp"
#include "hal/jack_drive.hpp"
#include "safety/hpc.hpp"

namespace sim {

class SimHpcNode {
public:
    SimHpcNode(const kin::Geometry& g, hal::CanBus& can0, hal::CanBus& can1,
               const safety::HpcScales& scales = safety::HpcScales());
    // Drain both endpoints into the HPC, run its cycle at now_ns, send what it says. A dead node
    // (killed) hears and says nothing.
    void process(std::int64_t now_ns);
    // Dead: a hang (SIGSTOP) until setDead(false) resumes it with its state as it was.
    void setDead(bool d) { m_dead = d; }
    bool dead() const { return m_dead; }
    // A restart of the program: the core as at power-up (Waiting, nothing latched), alive.
    void restart();
    safety::Hpc& hpc() { return *m_hpc; }
    const safety::Hpc& hpc() const { return *m_hpc; }
    std::uint32_t nmtStopsSent() const { return m_nmt_stops; }
    std::int64_t firstStoDropNs() const { return m_sto_drop_ns; }  // -1: STO never dropped after a release

private:
    kin::Geometry m_g;
    safety::HpcScales m_sc;
    std::optional<safety::Hpc> m_hpc;  // in place: a restart constructs it again without the heap
    hal::CanBus& m_can0;
    hal::CanBus& m_can1;
    bool m_dead = false;
    bool m_was_released = false;
    std::uint32_t m_nmt_stops = 0;
    std::int64_t m_sto_drop_ns = -1;
};

// A drive as the controller sees it, with an injectable bug after the controller (and its supervisor):
// the velocity that reaches the driver's RPDO is full speed (Full) or the negated command (WrongSign).
class RunawayDrive final : public hal::JackDrive {
public:
    enum class Bug : std::uint8_t { None, Full, WrongSign };
    void attach(hal::JackDrive* d) { m_d = d; }
    void setBug(Bug b, double full_mps = 0.020) { m_bug = b; m_full = full_mps; }
    hal::Status enable() override { return m_d->enable(); }
    hal::Status disable() override { return m_d->disable(); }
    hal::Status quickStop() override { return m_d->quickStop(); }
    hal::Status faultReset() override { return m_d->faultReset(); }
    hal::Status setVelocity(double v) override {
        if (m_bug == Bug::Full) v = m_full;
        else if (m_bug == Bug::WrongSign) v = -v;
        return m_d->setVelocity(v);
    }
    hal::DriveState state() const override { return m_d->state(); }
    std::uint16_t faultCode() const override { return m_d->faultCode(); }

private:
    hal::JackDrive* m_d = nullptr;
    Bug m_bug = Bug::None;
    double m_full = 0.020;
};

}  // namespace sim
