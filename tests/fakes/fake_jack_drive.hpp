// Spy for hal::JackDrive: records every request, returns a settable status, and (optionally) jumps
// straight to OperationEnabled on enable() so servo tests need no state machine.
#pragma once
#include <cstdint>
#include "hal/jack_drive.hpp"

namespace fakes {

class FakeJackDrive final : public hal::JackDrive {
public:
    hal::Status enable() override {
        ++enable_calls;
        if (result != hal::Status::Ok) return result;
        if (drive_state == hal::DriveState::Fault) return hal::Status::Fault;
        if (instant_enable) drive_state = hal::DriveState::OperationEnabled;
        return hal::Status::Ok;
    }
    hal::Status disable() override {
        ++disable_calls;
        if (result != hal::Status::Ok) return result;
        if (drive_state != hal::DriveState::Fault) drive_state = hal::DriveState::SwitchOnDisabled;
        return hal::Status::Ok;
    }
    hal::Status quickStop() override {
        ++quick_stop_calls;
        if (result != hal::Status::Ok) return result;
        if (drive_state == hal::DriveState::OperationEnabled) drive_state = hal::DriveState::QuickStopActive;
        last_velocity_mps = 0.0;
        return hal::Status::Ok;
    }
    hal::Status faultReset() override {
        ++fault_reset_calls;
        if (result != hal::Status::Ok) return result;
        if (drive_state == hal::DriveState::Fault) {
            drive_state = hal::DriveState::SwitchOnDisabled;
            fault_code = hal::drive_fault::kNone;
        }
        return hal::Status::Ok;
    }
    hal::Status setVelocity(double speed_mps) override {
        ++set_velocity_calls;
        if (result != hal::Status::Ok) return result;
        if (speed_mps != speed_mps) return hal::Status::Invalid;  // NaN
        if (drive_state != hal::DriveState::OperationEnabled) return hal::Status::NotReady;
        last_velocity_mps = speed_mps;
        return hal::Status::Ok;
    }
    hal::DriveState state() const override { return drive_state; }
    std::uint16_t faultCode() const override { return fault_code; }

    void fault(std::uint16_t code) { drive_state = hal::DriveState::Fault; fault_code = code; }

    hal::DriveState drive_state = hal::DriveState::SwitchOnDisabled;
    std::uint16_t fault_code = hal::drive_fault::kNone;
    hal::Status result = hal::Status::Ok;  // returned by every request when not Ok (bus error)
    bool instant_enable = true;
    double last_velocity_mps = 0.0;
    int enable_calls = 0, disable_calls = 0, quick_stop_calls = 0, fault_reset_calls = 0, set_velocity_calls = 0;
};

}  // namespace fakes
