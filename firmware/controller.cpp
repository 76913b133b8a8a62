#include "firmware/controller.hpp"

namespace fw {

namespace {
// Period and offset in 5 ms ticks, budget in us (DESIGN.md section 6). Safety runs after the servo
// in the same tick, before the setpoints leave (the servo's setVelocity is vetoed by safety's hold).
constexpr std::array<TaskSpec, 5> kTasks = {{
    {"servo", 1, 0, 1000, nullptr, nullptr},
    {"safety", 1, 0, 200, nullptr, nullptr},
    {"comms", 1, 0, 200, nullptr, nullptr},
    {"telemetry", 20, 1, 200, nullptr, nullptr},
    {"slow", 200, 3, 2000, nullptr, nullptr},
}};
}  // namespace

Controller::Controller(const kin::Geometry& g, const Devices& dev, const ServoConfig& scfg, const ModeLimits& mlim)
    : m_g(g), m_dev(dev), m_modes(g, mlim), m_servo(g, m_modes, dev.drives, dev.main, scfg), m_sched(*dev.cpu) {
    std::array<TaskSpec, 5> table = kTasks;
    table[0].fn = &Controller::taskServo;
    table[1].fn = &Controller::taskSafety;
    table[2].fn = &Controller::taskComms;
    table[3].fn = &Controller::taskTelemetry;
    table[4].fn = &Controller::taskSlow;
    m_sched.init(table.data(), table.size(), this);
    m_servo_task = m_sched.findTask("servo");
}

bool Controller::init() { return m_servo.init(); }

void Controller::runTick(std::uint32_t tick) {
    m_tick = tick;
    m_sched.runTick(tick);
}

bool Controller::submit(const Command& c) {
    if (m_queue.size() == m_queue.capacity()) return false;
    m_queue.push(c);
    return true;
}

void Controller::taskServo(void* p) { static_cast<Controller*>(p)->m_servo.tick(); }

// Minimal supervisor until the safety issue: any limit switch tripped or a servo fault holds the
// jacks still and latches.
void Controller::taskSafety(void* p) {
    auto* c = static_cast<Controller*>(p);
    std::uint32_t f = c->m_servo.state().faults;
    if (c->m_dev.limits) {
        hal::LimitSnapshot snap{};
        if (c->m_dev.limits->read(snap) != hal::Status::Ok || snap.anyTripped()) f |= 1u << 16;
    }
    if (f) {
        c->m_safety_faults |= f;
        c->m_servo.hold();
    } else if (c->m_safety_faults) {
        c->m_servo.hold();  // latched: stays still until a reset (safety issue)
    }
}

void Controller::taskComms(void* p) {
    auto* c = static_cast<Controller*>(p);
    Command cmd;
    while (c->m_queue.pop(cmd)) {
        CommandResult r = CommandResult::Ok;
        switch (cmd.kind) {
            case Command::Kind::Preset: r = c->m_modes.preset(kin::MountAngles{cmd.az, cmd.el, cmd.hexpol}); break;
            case Command::Kind::Stow: r = c->m_modes.stow(); break;
            case Command::Kind::Stop: r = c->m_modes.stop(); break;
        }
        c->m_last_result = r;
        if (r != CommandResult::Ok) ++c->m_rejected;
    }
}

void Controller::taskSlow(void* p) { static_cast<Controller*>(p)->m_servo.slowUpdate(); }

void Controller::taskTelemetry(void* p) {
    auto* c = static_cast<Controller*>(p);
    const ServoState& s = c->m_servo.state();
    TelemetryRecord r;
    r.tick = c->m_tick;
    r.time_ns = static_cast<std::int64_t>(c->m_tick) * kTickNs;
    r.mode = c->m_modes.mode();
    r.cmd_az = s.commanded.az;
    r.cmd_el = s.commanded.el;
    r.cmd_hexpol = s.commanded.hexpol;
    r.act_az = s.actual.az;
    r.act_el = s.actual.el;
    r.act_hexpol = s.actual.hexpol;
    for (int i = 0; i < 6; ++i) {
        r.len_target[i] = s.target[i];
        r.len_main[i] = s.measured[i];
        hal::EncoderReading a = c->m_dev.aux[i] ? c->m_dev.aux[i]->read() : hal::EncoderReading{};
        r.len_aux[i] = a.valid ? hal::auxEncoderScale().toMetres(a.counts) : 0.0;
        r.speed_cmd[i] = s.command[i];
        r.following[i] = s.following[i];
    }
    r.faults = s.faults | c->m_safety_faults;
    r.time_scale = s.time_scale;
    r.saturation = s.saturation;
    const TaskStats& ts = c->m_sched.taskStats(static_cast<std::size_t>(c->m_servo_task));
    r.servo_last_ns = ts.last_ns;
    r.servo_max_ns = ts.max_ns;
    c->m_telemetry.push(r);
}

}  // namespace fw
