// Return codes shared by every HAL interface (hal::Status) and their names for logs/telemetry.
// Hardware and input errors are reported through these, never through asserts or exceptions.
#pragma once
#include <cstdint>

namespace hal {

enum class [[nodiscard]] Status : std::uint8_t {
    Ok = 0,         // done (or accepted; a command takes effect at the next bus cycle)
    NotReady,       // device not in a state that accepts the request (e.g. velocity before enable)
    Fault,          // device reports a fault; read its fault code
    QueueFull,      // transmit/command queue full, request dropped, retry next tick
    Invalid,        // argument rejected (NaN, out of the representable range, bad index)
    Timeout,        // no answer from the device within its deadline (bus or node lost)
    Unsupported,    // the implementation does not provide this operation
};

constexpr const char* statusName(Status s) {
    switch (s) {
        case Status::Ok: return "Ok";
        case Status::NotReady: return "NotReady";
        case Status::Fault: return "Fault";
        case Status::QueueFull: return "QueueFull";
        case Status::Invalid: return "Invalid";
        case Status::Timeout: return "Timeout";
        case Status::Unsupported: return "Unsupported";
    }
    return "?";
}

}  // namespace hal
