// hal value types: limit switch snapshot bits, temperature validity, status and state names, PosixClock.
#include "hal/jack_drive.hpp"
#include "hal/limit_switches.hpp"
#include "hal/posix_clock.hpp"
#include "hal/status.hpp"
#include "hal/temperature.hpp"

#include "CppUTest/TestHarness.h"

TEST_GROUP(HalTypes) {};

TEST(HalTypes, LimitSnapshotBits) {
    hal::LimitSnapshot s;
    s.valid = true;
    CHECK_FALSE(s.anyTripped());
    s.ujoint_mask = 1u << 11;
    CHECK(s.ujoint(11));
    CHECK_FALSE(s.ujoint(10));
    CHECK_FALSE(s.ujoint(12));
    CHECK(s.anyTripped());
    s.ujoint_mask = 0;
    s.jack_high_mask = 1u << 5;
    CHECK(s.jackHigh(5));
    CHECK_FALSE(s.jackLow(5));
    CHECK(s.anyTripped());
    s.jack_high_mask = 0;
    s.estop = true;
    CHECK(s.anyTripped());
}

TEST(HalTypes, InvalidLimitSnapshotIsTripped) {
    hal::LimitSnapshot s;  // default: not valid
    CHECK(s.anyTripped());
}

TEST(HalTypes, TemperatureValidity) {
    CHECK(hal::TemperatureReading::fromKelvin(290.0).valid);
    DOUBLES_EQUAL(16.85, hal::TemperatureReading::fromKelvin(290.0).celsius(), 1e-12);
    CHECK_FALSE(hal::TemperatureReading::fromKelvin(std::numeric_limits<double>::quiet_NaN()).valid);
    CHECK_FALSE(hal::TemperatureReading::fromKelvin(std::numeric_limits<double>::infinity()).valid);
    CHECK_FALSE(hal::TemperatureReading::fromKelvin(0.0).valid);      // shorted
    CHECK_FALSE(hal::TemperatureReading::fromKelvin(1000.0).valid);   // open (pull-up) reads huge
    CHECK(hal::TemperatureReading::fromKelvin(hal::kTemperatureMin_K).valid);
    CHECK(hal::TemperatureReading::fromKelvin(hal::kTemperatureMax_K).valid);
}

TEST(HalTypes, Names) {
    STRCMP_EQUAL("QueueFull", hal::statusName(hal::Status::QueueFull));
    STRCMP_EQUAL("OperationEnabled", hal::driveStateName(hal::DriveState::OperationEnabled));
    STRCMP_EQUAL("Fault", hal::driveStateName(hal::DriveState::Fault));
}

TEST(HalTypes, PosixClockIsMonotonicAndWaitsAbsolute) {
    hal::PosixClock clock;
    const std::int64_t t0 = clock.monotonicNs();
    CHECK(clock.waitUntil(t0 - 1'000'000) == hal::Status::Ok);  // already past: returns at once
    CHECK(clock.waitUntil(t0 + 2'000'000) == hal::Status::Ok);
    CHECK(clock.monotonicNs() >= t0 + 2'000'000);
    // UTC after 2020-01-01 on any sane machine.
    CHECK(clock.utcNs() > 1'577'836'800'000'000'000);
    hal::MonotonicCpuTimer cpu;
    const std::int64_t a = cpu.nowNs();
    const std::int64_t b = cpu.nowNs();
    CHECK(b >= a);
}
