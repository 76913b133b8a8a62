#include "host-sim/sim_board.hpp"

namespace sim {

SimBoard::SimBoard(const SimConfig& cfg) : m_cfg(cfg) {
    kin::buildGeometry(kin::kDefaultGeometry, m_nominal);
    kin::buildGeometry(cfg.true_geometry, m_true);
    // Start pose: stow or neutral, in the true geometry.
    kin::Pose start;
    if (cfg.start_stowed) start.t = kin::Vec3(0, 0, m_true.stow_dz);
    kin::LegSet legs;
    kin::inverseKinematics(m_true, start, legs);
    for (int i = 0; i < 6; ++i) m_plants[i] = JackPlant(cfg.plant, legs.length[i]);
    fw::Devices dev;
    std::array<const JackPlant*, 6> pp{};
    for (int i = 0; i < 6; ++i) {
        m_drives[i] = std::make_unique<SimJackDrive>(m_plants[i]);
        m_main[i] = std::make_unique<SimMainEncoder>(m_plants[i], m_clock);
        m_aux[i] = std::make_unique<SimAuxEncoder>(m_plants[i], m_clock);
        dev.drives[i] = m_drives[i].get();
        dev.main[i] = m_main[i].get();
        dev.aux[i] = m_aux[i].get();
        pp[i] = &m_plants[i];
    }
    m_limits = std::make_unique<SimLimitSwitches>(pp, m_clock);
    dev.limits = m_limits.get();
    dev.cpu = cfg.real_cpu_timer ? static_cast<hal::CpuTimer*>(&m_real_cpu) : &m_sim_cpu;
    m_ctrl = std::make_unique<fw::Controller>(m_nominal, dev, cfg.servo, cfg.limits);
    m_true_fk = std::make_unique<kin::ForwardKinematics>(m_true);
    m_truth.pose = start;
}

bool SimBoard::init() {
    updateTruth();
    return m_ctrl->init();
}

void SimBoard::updateTruth() {
    kin::Lengths L;
    for (int i = 0; i < 6; ++i) {
        L[i] = m_plants[i].lengthM();
        m_truth.speed[i] = m_plants[i].velocityMps();
    }
    m_truth.length = L;
    kin::Pose p;
    if (m_true_fk->solve(L, m_truth.pose, p).status == kin::FkStatus::Ok ||
        m_true_fk->solveCold(L, p).status == kin::FkStatus::Ok)
        m_truth.pose = p;
    kin::mountFromPose(m_true, m_truth.pose, m_truth.angles.az, m_truth.angles);
    kin::LegSet legs;
    kin::inverseKinematics(m_true, m_truth.pose, legs);
    kin::UJointSet uj;
    kin::ujointAngles(m_true, m_truth.pose, legs, uj);
    m_truth.ujoint_max = uj.max_abs;
    // u-joint end switches: a joint beyond its limit opens its switch.
    std::uint16_t mask = 0;
    for (int i = 0; i < 6; ++i) {
        auto over = [&](const kin::UJointAngles& a) {
            return std::fabs(a.a1) > m_true.ujoint_max || std::fabs(a.a2) > m_true.ujoint_max;
        };
        if (over(uj.lower[i])) mask |= static_cast<std::uint16_t>(1u << i);
        if (over(uj.upper[i])) mask |= static_cast<std::uint16_t>(1u << (6 + i));
    }
    m_limits->setUJointMask(mask);
    hal::LimitSnapshot snap{};
    m_limits->read(snap);
    m_truth.limit_tripped = snap.anyTripped();
}

void SimBoard::step() {
    m_ctrl->runTick(m_tick);
    for (auto& p : m_plants) p.step();
    m_clock.advance(fw::kTickNs);
    ++m_tick;
    updateTruth();
}

}  // namespace sim
