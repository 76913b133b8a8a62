// Unit tests of safety::SafetyMonitor: it reads the safety devices (fakes) each tick and feeds the
// supervisor; failed reads are fail-safe; a missing required device vetoes everything.
#include "CppUTest/TestHarness.h"
#include "kinematics/mount.hpp"
#include "safety/monitor.hpp"
#include "tests/fakes/fake_jack_drive.hpp"
#include "tests/fakes/fake_sensors.hpp"
#include "tests/support/alloc_counter.hpp"

namespace {
const kin::Geometry& geomM() {
    static kin::Geometry g = [] {
        kin::Geometry x;
        kin::buildGeometry(kin::kDefaultGeometry, x);
        return x;
    }();
    return g;
}

struct MonitorRig {
    std::array<fakes::FakeEncoder, 6> aux;
    std::array<fakes::FakeJackDrive, 6> drives;
    fakes::FakeLimitSwitches limits;
    fakes::FakeWeather weather;
    fakes::FakeTemperatureSensors temps{278.15};
    safety::MonitorDevices dev;
    safety::ServoSnapshot snap;
    std::int64_t now = 1'000'000'000;

    MonitorRig() {
        for (int i = 0; i < 6; ++i) {
            dev.aux[i] = &aux[i];
            dev.drives[i] = &drives[i];
            drives[i].drive_state = hal::DriveState::OperationEnabled;
        }
        dev.limits = &limits;
        dev.weather = &weather;
        dev.temperatures = &temps;
        weather.reading.wind_speed_mps = 4.0;
        snap.target = kin::MountAngles{1.0, 50 * kin::kDeg, 0.1};
        kin::LegSet legs;
        kin::inverseKinematics(geomM(), kin::poseFromMount(geomM(), snap.target), legs);
        const hal::EncoderScale s = hal::auxEncoderScale();
        for (int i = 0; i < 6; ++i) {
            aux[i].set(s.toCounts(legs.length[i]), true, now);
            snap.main_m[i] = legs.length[i];
        }
    }
    void advance() {
        now += 5'000'000;
        snap.now_ns = now;
        for (auto& a : aux) a.reading.timestamp_ns = now;
    }
};
}  // namespace

TEST_GROUP(SafetyMonitor) {};

TEST(SafetyMonitor, ReadsEveryDeviceAndPassesTheSnapshot) {
    MonitorRig r;
    safety::SafetyMonitor m(geomM(), r.dev);
    CHECK(m.configured());
    r.advance();
    const safety::Output& o = m.tick(r.snap);
    CHECK(o.state == safety::State::Normal);
    CHECK_FALSE(o.veto);
    for (auto& a : r.aux) CHECK_EQUAL(1, a.reads);
    CHECK_EQUAL(1, r.limits.reads);
    CHECK_EQUAL(1, r.weather.reads);
    CHECK_EQUAL(1, r.temps.reads);
    DOUBLES_EQUAL(50 * kin::kDeg, o.aux_angles.el, 1 * kin::kArcsec);
    DOUBLES_EQUAL(4.0, m.lastInput().wind_mps, 0);
    // The drive's state and fault code reach the supervisor.
    r.drives[2].fault(hal::drive_fault::kOverTemperature);
    r.advance();
    m.tick(r.snap);
    CHECK(m.supervisor().state() == safety::State::Fault);
    CHECK(m.supervisor().log().firstCause() == safety::Cause::DriveFault);
    CHECK_EQUAL(2, m.supervisor().log().at(0).index);
}

TEST(SafetyMonitor, FailedLimitReadIsTreatedAsTripped) {
    MonitorRig r;
    safety::SafetyMonitor m(geomM(), r.dev);
    r.limits.result = hal::Status::Timeout;  // the snapshot itself still says valid
    r.advance();
    const safety::Output& o = m.tick(r.snap);
    CHECK(o.quick_stop);
    CHECK(m.supervisor().log().firstCause() == safety::Cause::LimitIoLost);
}

TEST(SafetyMonitor, WeatherTimeoutInhibitsUnstowAndWindGustRequestsStow) {
    MonitorRig r;
    safety::SafetyMonitor m(geomM(), r.dev);
    r.weather.result = hal::Status::Timeout;
    r.advance();
    CHECK(m.tick(r.snap).unstow_inhibit);
    r.weather.result = hal::Status::Ok;
    r.weather.reading.wind_speed_mps = 31.0;
    r.advance();
    CHECK(m.tick(r.snap).stow_request);
}

TEST(SafetyMonitor, OptionalDevicesMayBeAbsentRequiredOnesMayNot) {
    MonitorRig r;
    r.dev.weather = nullptr;
    r.dev.temperatures = nullptr;
    safety::SafetyMonitor m(geomM(), r.dev);
    CHECK(m.configured());
    r.advance();
    CHECK(m.tick(r.snap).state == safety::State::Normal);
    r.dev.aux[4] = nullptr;
    safety::SafetyMonitor bad(geomM(), r.dev);
    CHECK_FALSE(bad.configured());
    const safety::Output& o = bad.tick(r.snap);
    CHECK(o.veto);
    CHECK(o.quick_stop);
}

TEST(SafetyMonitor, NoAllocationPerTick) {
    MonitorRig r;
    safety::SafetyMonitor m(geomM(), r.dev);
    r.advance();
    m.tick(r.snap);
    testsupport::AllocationScope scope;
    for (int k = 0; k < 500; ++k) {
        r.advance();
        m.tick(r.snap);
    }
    CHECK_EQUAL(0u, scope.count());
    CHECK(m.supervisor().state() == safety::State::Normal);
}
