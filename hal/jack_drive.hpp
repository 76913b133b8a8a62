// hal::JackDrive: one jack's motor drive (CiA 402-like power state machine, velocity setpoint in
// SI metres per second of jack length). The device driver converts to motor units; no protocol here.
#pragma once
#include <cstdint>
#include "hal/status.hpp"

namespace hal {

// CiA 402 power states (the drive's statusword decoded).
enum class DriveState : std::uint8_t {
    NotReady,          // booting / not ready to switch on
    SwitchOnDisabled,  // power stage off, brake engaged; the state after power-up, disable, fault reset
    ReadyToSwitchOn,
    SwitchedOn,
    OperationEnabled,  // the only state that follows velocity setpoints
    QuickStopActive,   // decelerating on the quick-stop ramp; ends in SwitchOnDisabled at standstill
    Fault,             // power stage off; faultCode() says why; leave with faultReset()
};

constexpr const char* driveStateName(DriveState s) {
    switch (s) {
        case DriveState::NotReady: return "NotReady";
        case DriveState::SwitchOnDisabled: return "SwitchOnDisabled";
        case DriveState::ReadyToSwitchOn: return "ReadyToSwitchOn";
        case DriveState::SwitchedOn: return "SwitchedOn";
        case DriveState::OperationEnabled: return "OperationEnabled";
        case DriveState::QuickStopActive: return "QuickStopActive";
        case DriveState::Fault: return "Fault";
    }
    return "?";
}

// Fault codes (CiA 301/402 emergency error codes; 0xFFxx are this project's own).
namespace drive_fault {
constexpr std::uint16_t kNone = 0x0000;
constexpr std::uint16_t kOverCurrent = 0x2310;
constexpr std::uint16_t kOverVoltage = 0x3210;
constexpr std::uint16_t kUnderVoltage = 0x3220;
constexpr std::uint16_t kOverTemperature = 0x4310;
constexpr std::uint16_t kMotorEncoder = 0x7305;
constexpr std::uint16_t kCommunication = 0x8100;
constexpr std::uint16_t kFollowingError = 0x8611;
constexpr std::uint16_t kEndOfTravel = 0xFF01;
constexpr std::uint16_t kSafeTorqueOff = 0xFF20;  // the STO input went low while the drive produced torque
}  // namespace drive_fault

// Requests are asynchronous: Ok means accepted; watch state() for the transition.
class JackDrive {
protected:
    ~JackDrive() = default;  // not deleted through a JackDrive*: no deleting destructor, no operator delete
public:
    // Walk the state machine to OperationEnabled (takes a few bus cycles).
    // Ok accepted; Fault if in Fault (faultReset first); NotReady while a quick stop is still running.
    virtual Status enable() = 0;
    // Power stage off, brake engaged (SwitchOnDisabled). Always accepted unless the bus is down.
    virtual Status disable() = 0;
    // Decelerate on the drive's quick-stop ramp, then SwitchOnDisabled. Ok also when already stopped.
    virtual Status quickStop() = 0;
    // Leave Fault for SwitchOnDisabled. Ok also when not in Fault (no-op).
    virtual Status faultReset() = 0;
    // Velocity of jack length in m/s (+ = longer). Ok accepted (the drive clamps to its speed limit);
    // NotReady when not OperationEnabled (the setpoint is discarded); Invalid for NaN/inf.
    virtual Status setVelocity(double speed_mps) = 0;
    virtual DriveState state() const = 0;
    // Last fault code (drive_fault::*), kNone when not in Fault.
    virtual std::uint16_t faultCode() const = 0;
};

}  // namespace hal
