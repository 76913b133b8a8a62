#include "host-sim/sim/sim_board.hpp"

#include <cmath>

namespace sim {

namespace {
// Physical inputs of the plant's jack errors at a pose: temperatures and the spindle twist.
corr::Inputs plantInputs(const SimConfig& cfg, const kin::Geometry& g, const kin::Pose& pose) {
    corr::Inputs in;
    for (auto& j : in.jack_temp_c) j.fill(cfg.plant_temperature_k - 273.15);
    kin::LegSet legs;
    kin::inverseKinematics(g, pose, legs);
    kin::legTwist(g, pose, legs, in.beta);
    return in;
}
}  // namespace

SimBoard::SimBoard(const SimConfig& cfg) : m_cfg(cfg) {
    kin::buildGeometry(cfg.controller_geometry, m_nominal);
    kin::buildGeometry(cfg.true_geometry, m_true);
    // Start pose: stow or neutral, in the true geometry.
    kin::Pose start;
    if (cfg.start_stowed) start.t = kin::Vec3(0, 0, m_true.stow_dz);
    kin::LegSet legs;
    kin::inverseKinematics(m_true, start, legs);
    kin::Lengths start_len = legs.length;
    if (cfg.plant_jack_errors) {
        corr::Inputs in = plantInputs(cfg, m_true, start);
        corr::Values v;
        corr::jackInverse(*cfg.plant_jack_errors, corr::Switches{}, in, legs.length, start_len, v);
    }
    for (int i = 0; i < 6; ++i) {
        JackPlantParams pp = cfg.plant;
        if (cfg.plant_scales) {
            pp.main_scale = cfg.plant_main_scale[static_cast<std::size_t>(i)];
            pp.aux_scale = cfg.plant_aux_scale[static_cast<std::size_t>(i)];
        }
        m_plants[i] = JackPlant(pp, start_len[i]);
    }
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
    m_temps = std::make_unique<SimTemperatures>(m_clock, cfg.plant_temperature_k);
    m_weather = std::make_unique<SimWeather>(m_clock);
    dev.temperatures = m_temps.get();
    dev.weather = m_weather.get();
    dev.clock = &m_clock;
    if (cfg.canopen) {
        std::array<JackPlant*, 6> plants{};
        for (int i = 0; i < 6; ++i) plants[i] = &m_plants[i];
        fw::canopen::NetworkParams np;
        np.hpc = cfg.hpc;
        np.nodes = cfg.nodes;
        np.main_scale = cfg.servo.main_scale;  // the drivers' scales: the controller's calibration
        np.aux_scale = cfg.aux_scale;
        m_link = std::make_unique<SimCanopenLink>(plants, m_clock, np, cfg.hpc ? &m_nominal : nullptr);
        m_link->nodes().sensors().setSources(m_temps.get(), m_weather.get());  // the sensor node reads these
        m_link->fillDevices(dev);  // drives, main and aux encoders, limit switches, sensors over CANopen
        if (cfg.hpc)
            for (int i = 0; i < 6; ++i) {  // the fault campaign's servo bug sits between them
                m_runaway[i].attach(dev.drives[i]);
                dev.drives[i] = &m_runaway[i];
            }
    }
    dev.cpu = cfg.real_cpu_timer ? static_cast<hal::CpuTimer*>(&m_real_cpu) : &m_sim_cpu;
    m_ctrl = std::make_unique<fw::Controller>(m_nominal, dev, cfg.canopen ? fw::canopen::servoConfig(cfg.servo) : cfg.servo,
                                              cfg.limits, cfg.safety, cfg.aux_scale);
    m_corrections = std::make_unique<corr::CorrectionBuffer>();
    m_ctrl->servo().attachSensors(dev.temperatures, dev.weather);  // over CANopen when cfg.canopen
    m_ctrl->servo().setNominalParams(cfg.controller_geometry);
    m_ctrl->servo().setCorrections(m_corrections.get());
    m_true_fk = std::make_unique<kin::ForwardKinematics>(m_true);
    m_truth.pose = start;
    m_acu_board = std::make_unique<LockstepBoard>(m_clock, m_link.get());
    m_acu = std::make_unique<fw::Acu>(*m_acu_board, m_ctrl.get());
    if (cfg.plant.mech.enabled) {
        m_seen_fk = std::make_unique<kin::ForwardKinematics>(m_true);
        m_seen_pose = start;
        m_truth.mech = true;
        m_wind = WindField(cfg.wind, cfg.wind_seed);
        applyLoads();  // the start pose's loads: the jacks compress before the controller's first look
        for (int i = 0; i < 6; ++i) m_plants[i].setLength(start_len[i]);
    } else if (cfg.wind.speed_mps > 0.0) {
        m_weather->setWind(cfg.wind.speed_mps, cfg.wind.from_deg * kin::kDeg);  // ideal plant: the anemometer only
    }
}

void SimBoard::setWind(double speed_mps, double from_deg) {
    WindParams w = m_cfg.wind;
    w.speed_mps = speed_mps;
    w.from_deg = from_deg;
    m_cfg.wind = w;
    m_wind = WindField(w, m_cfg.wind_seed + m_tick);
    m_wind_t0 = timeS();
    if (!m_cfg.plant.mech.enabled) m_weather->setWind(speed_mps, from_deg * kin::kDeg);
}

void SimBoard::applyLoads() {
    const double u = m_wind.speed(timeS() - m_wind_t0);
    m_truth.wind_mps = u;
    m_weather->setWind(u, m_cfg.wind.from_deg * kin::kDeg);  // the anemometer sees the gust
    kin::LegSet legs;
    kin::inverseKinematics(m_true, m_truth.pose, legs);
    kin::Wrench w = kin::gravityWrench(m_cfg.plant_mass, m_truth.pose, legs);
    if (u > 0.0) {
        const kin::Wrench ww = windWrench(m_cfg.wind, u, m_truth.pose, legs);
        w.force += ww.force;
        w.torque += ww.torque;
    }
    kin::Lengths f{};
    kin::legForces(legs, w, f);
    for (int i = 0; i < 6; ++i) m_plants[i].setLoad(f[i]);
}

// The plants do not move during the boot: the truth at its start is the truth at the controller's init.
bool SimBoard::init() {
    updateTruth();
    int cycles = 0;
    return bootLockstep(*m_acu, m_clock, 400, cycles);
}

kin::Lengths SimBoard::trueLengths(const kin::Pose& near) {
    kin::Lengths L;
    for (int i = 0; i < 6; ++i) L[i] = m_plants[i].lengthM();
    if (m_cfg.plant_jack_errors) {
        corr::Inputs in = plantInputs(m_cfg, m_true, near);  // twist of the previous pose: it moves slowly
        corr::Values v;
        kin::Lengths Lt;
        corr::jackForward(*m_cfg.plant_jack_errors, corr::Switches{}, in, L, Lt, v);
        return Lt;
    }
    return L;
}

void SimBoard::updateTruth() {
    kin::Lengths L = trueLengths(m_truth.pose);
    for (int i = 0; i < 6; ++i) m_truth.speed[i] = m_plants[i].velocityMps();
    m_truth.length = L;
    kin::Pose p;
    const bool warm = m_true_fk->solve(L, m_truth.pose, p, m_true_warm).status == kin::FkStatus::Ok;
    if (warm || m_true_fk->solveCold(L, p).status == kin::FkStatus::Ok) m_truth.pose = p;
    kin::mountFromPose(m_true, m_truth.pose, m_truth.angles.az, m_truth.angles);
    kin::LegSet ik;
    if (!warm) kin::inverseKinematics(m_true, m_truth.pose, ik);
    const kin::LegSet& legs = warm ? m_true_fk->solutionLegs(m_true_warm) : ik;
    // u-joint end switches: a joint beyond its limit opens its switch. The largest angle by
    // kin::ujointMaxAngle (2 inverse trig calls); the 24 angles, which say which switch, only within
    // 1 urad of the limit (the two agree to a few ulps).
    m_truth.ujoint_max = kin::ujointMaxAngle(m_true, m_truth.pose, legs);
    std::uint16_t mask = 0;
    if (m_truth.ujoint_max > m_true.ujoint_max - 1e-6) {
        kin::UJointSet uj;
        kin::ujointAngles(m_true, m_truth.pose, legs, uj);
        m_truth.ujoint_max = uj.max_abs;
        for (int i = 0; i < 6; ++i) {
            auto over = [&](const kin::UJointAngles& a) {
                return std::fabs(a.a1) > m_true.ujoint_max || std::fabs(a.a2) > m_true.ujoint_max;
            };
            if (over(uj.lower[i])) mask |= static_cast<std::uint16_t>(1u << hal::lowerUJointSwitch(i));
            if (over(uj.upper[i])) mask |= static_cast<std::uint16_t>(1u << hal::upperUJointSwitch(i));
        }
    }
    m_limits->setUJointMask(mask);
    if (m_link) m_link->nodes().io().setUJointMask(mask);
    hal::LimitSnapshot snap{};
    (void)m_limits->read(snap);  // the simulated switches always answer
    m_truth.limit_tripped = snap.anyTripped();
    if (m_truth.mech) {
        // What the controller can know: the worm-side lengths plus its own unseen estimate, as a
        // pose in the true geometry; the rest of the true pose's error it cannot see.
        const kin::Lengths& est = m_ctrl->servo().law().unseen();
        const bool model = m_ctrl->servo().law().loadModelOn();
        kin::Lengths seen;
        for (int i = 0; i < 6; ++i) {
            seen[i] = m_plants[i].wormLengthM() + (model ? est[i] : 0.0);
            m_truth.unseen_m[i] = L[i] - seen[i];
            m_truth.load_n[i] = m_plants[i].loadN();
            m_truth.torque_nm[i] = m_plants[i].peakTorqueNm();
        }
        kin::Pose sp;
        if (m_seen_fk->solve(seen, m_seen_pose, sp, m_seen_warm).status == kin::FkStatus::Ok ||
            m_seen_fk->solveCold(seen, sp).status == kin::FkStatus::Ok)
            m_seen_pose = sp;
        kin::mountFromPose(m_true, m_seen_pose, m_truth.believed.az, m_truth.believed);
    }
}

void SimBoard::setAcuFailure(AcuFailure f) {
    m_acu_failure = f;
    if (!m_link) return;
    for (int b = 0; b < 2; ++b) {
        m_link->masterEndpoint(b).setDetached(f == AcuFailure::Killed);
        m_link->masterEndpoint(b).setDropCyclic(f == AcuFailure::LoopStopped);
    }
}

void SimBoard::setRunaway(int jack, RunawayDrive::Bug bug) {
    for (int i = 0; i < 6; ++i)
        if (jack < 0 || jack == i) m_runaway[i].setBug(bug);
}

void SimBoard::step() {
    const std::int64_t t = m_clock.monotonicNs();
    if (m_acu->phase() == fw::Acu::Phase::Boot && m_acu->cycles() == 0) m_acu->startWithoutInit(t);  // init() skipped
    if (m_acu_failure == AcuFailure::Frozen || m_acu_failure == AcuFailure::Killed) m_acu_board->afterTransmit(t);  // the others go on
    else m_acu->cycle(t);  // receive (PDOs of the last SYNC), controller tick, SYNC and RPDOs out, nodes answer
    if (m_truth.mech) applyLoads();  // loads of the pose the platform has now, for this step
    for (auto& p : m_plants) p.step();
    m_clock.advance(fw::kTickNs);
    ++m_tick;
    updateTruth();
}

}  // namespace sim
