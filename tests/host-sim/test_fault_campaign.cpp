#include "CppUTest/TestHarness.h"
#include "host-sim/sim/fault_campaign.hpp"

TEST_GROUP(FaultCampaign) {};

TEST(FaultCampaign, LimitSwitchDetectedWithinOneTickAtEveryMoment) {
    const auto rows = sim::runFaultCampaign(7, false, "limit switch");
    CHECK_EQUAL(3u, rows.size());
    for (const auto& r : rows) {
        CHECK(r.injectable);
        CHECK(r.detected_ms > 0);
        CHECK(r.detected_ms <= 5.0);
        STRCMP_EQUAL("LimitSwitch", r.cause.c_str());
        STRCMP_EQUAL("still", r.end.c_str());
        CHECK_TRUE(r.pass);
    }
}

TEST(FaultCampaign, DriveFaultTripsAndTheMountEndsStill) {
    const auto rows = sim::runFaultCampaign(7, false, "drive fault");
    CHECK_EQUAL(3u, rows.size());
    for (const auto& r : rows) {
        STRCMP_EQUAL("DriveFault", r.cause.c_str());
        CHECK(r.detected_ms > 0 && r.detected_ms <= r.limit_ms);
        CHECK(r.excursion_mm <= 0.5);
        CHECK(r.excursion_arcsec == 0.0);
        CHECK_TRUE(r.pass);
    }
}

TEST(FaultCampaign, ServoOverrunsTripTheWatchdogOnTheThirdTick) {
    const auto rows = sim::runFaultCampaign(7, false, "servo overruns");
    CHECK_EQUAL(3u, rows.size());
    for (const auto& r : rows) {
        STRCMP_EQUAL("Watchdog", r.cause.c_str());
        DOUBLES_EQUAL(15.0, r.detected_ms, 1e-9);  // 3 ticks of 5 ms
        STRCMP_EQUAL("still", r.end.c_str());
        CHECK_TRUE(r.pass);
    }
}

TEST(FaultCampaign, BusOffIsReportedByTheMasterAndStopsTheMount) {
    const auto rows = sim::runFaultCampaign(7, false, "CAN bus-off");
    CHECK_EQUAL(6u, rows.size());
    for (const auto& r : rows) {
        CHECK(r.injectable);
        CHECK(r.detected_ms > 0 && r.detected_ms <= 10.0);
        STRCMP_EQUAL("still", r.end.c_str());
        CHECK(r.excursion_mm <= 0.5);
        CHECK_TRUE(r.pass);
    }
    std::FILE* devnull = std::fopen("/dev/null", "w");
    CHECK(devnull != nullptr);
    CHECK_EQUAL(0, sim::printFaultTable(devnull, rows));
    std::fclose(devnull);
}

TEST(FaultCampaign, JumpingMainEncoderIsReportedAsADiscrepancy) {
    const auto rows = sim::runFaultCampaign(3, false, "main encoder jump");
    CHECK_EQUAL(3u, rows.size());
    for (const auto& r : rows) {
        CHECK(r.cause == "MainAuxJack" || r.cause == "MainAuxPointing");
        CHECK(r.detected_ms <= 10.0);
        CHECK_TRUE(r.pass);
    }
}

TEST(FaultCampaign, ShortSoakInjectsFaultsAndFindsNoViolation) {
    const sim::SoakResult a = sim::runSoak(0.05, 11);  // 3 simulated minutes
    CHECK(a.ticks == 36000u);
    CHECK(a.commands > 10u);
    CHECK(a.faults_injected > 0u);
    CHECK_EQUAL(0u, a.violations);
    const sim::SoakResult b = sim::runSoak(0.05, 11);
    CHECK_EQUAL(a.commands, b.commands);
    CHECK_EQUAL(a.faults_injected, b.faults_injected);
    CHECK_EQUAL(a.latches, b.latches);
    const sim::SoakResult c = sim::runSoak(0.05, 12);
    CHECK(c.commands != a.commands || c.faults_injected != a.faults_injected || c.latches != a.latches);
}

// After each injected fault that latched, the operator's reset is accepted and the mount moves again.
TEST(FaultCampaign, ShortSoakRecoversFromEveryLatchedFault) {
    const sim::SoakResult a = sim::runSoak(0.05, 11);
    CHECK(a.latches > 0u);
    CHECK(a.resets_accepted > 0u);
    CHECK(a.recoveries > 0u);
    CHECK_EQUAL(0u, a.unrecovered);
    CHECK(a.resets_accepted >= a.recoveries);
}

// The negative control: a controller that ignores resets stays latched, and the soak fails it.
TEST(FaultCampaign, SoakFailsAControllerThatIgnoresResets) {
    const sim::SoakResult a = sim::runSoak(0.05, 11, false, true);
    CHECK(a.latches > 0u);
    CHECK(a.unrecovered > 0u);
    CHECK_EQUAL(0u, a.recoveries);
    CHECK(a.violations >= a.unrecovered);
    bool named = false;
    for (const auto& s : a.violation_text) named = named || s.find("no recovery") != std::string::npos;
    CHECK(named);
}
