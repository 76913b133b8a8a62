// hal::SocketCan: hal::CanBus on a Linux SocketCAN raw socket (non-blocking, receive filters, error
// frames -> bus-off / error-passive / restarted, ENOBUFS -> QueueFull, the interface down (ENETDOWN on
// a send or a receive) -> BusOff until a send goes out again, kernel receive timestamps SO_TIMESTAMPNS).
#pragma once
#include <cstddef>
#include "hal/can.hpp"
#include "hal/status.hpp"

namespace hal {

class SocketCan final : public CanBus {
public:
    SocketCan() = default;
    ~SocketCan();
    SocketCan(const SocketCan&) = delete;
    SocketCan& operator=(const SocketCan&) = delete;

    // Opens and binds a raw CAN socket on ifname ("can0", "vcan0"). Ok; Unsupported when the kernel has
    // no AF_CAN; Invalid for an unknown interface; Fault for any other failure. errorText() says which.
    Status open(const char* ifname);
    void close();
    bool isOpen() const { return m_fd >= 0; }
    // Kernel acceptance filters (CAN_RAW_FILTER); n = 0 receives everything. Error frames always pass.
    Status setFilters(const CanFilter* filters, std::size_t n);

    CanTx send(const CanFrame& f) override;
    bool receive(CanRxFrame& out) override;
    CanBusState state() const override { return m_state; }
    const CanBusStats& stats() const override { return m_stats; }
    const char* name() const override { return m_name; }
    const char* errorText() const { return m_error; }
    int fd() const { return m_fd; }

private:
    void setError(const char* what, int err);
    int m_fd = -1;
    char m_name[17] = {};
    char m_error[128] = {};
    CanBusState m_state = CanBusState::ErrorActive;
    CanBusStats m_stats{};
    std::uint32_t m_last_drops = 0;
    bool m_link_down = false;  // ENETDOWN seen (ip link set down): BusOff until a write succeeds
    void linkDown();
};

// Opens "CAN0,CAN1" (a --bus value) as the two buses: Ok, or the failure with the reason in why (the
// value without a comma, or the socket's own error) and neither bus left open. NotReady: an interface
// of that name does not exist (yet: a USB adapter or a driver module that comes up later).
Status openBusPair(const char* spec, SocketCan& can0, SocketCan& can1, char* why, std::size_t cap);

}  // namespace hal
