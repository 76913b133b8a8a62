// A non-blocking stream server for the TCS interface: the StreamServer interface the firmware polls,
// and its POSIX TCP implementation (listen/accept/read/write on one IPv4 ADDR:PORT, fixed client slots).
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "hal/status.hpp"

namespace hal {

// Connections the server holds at once: the TCS server's 8 sessions, its reserved one, and one spare
// to write a refusal on.
constexpr int kMaxStreamSlots = 10;

// Polled every tick; no call blocks. Slots are 0..kMaxStreamSlots-1.
class StreamServer {
protected:
    ~StreamServer() = default;  // not deleted through a StreamServer*: no deleting destructor, no operator delete
public:
    // A newly accepted connection: its slot, and the peer's IPv4 address (host byte order); -1 when none.
    virtual int accept(std::uint32_t& peer_ipv4) = 0;
    // Up to n bytes into buf: > 0 bytes read, 0 nothing available now, -1 end of input (the peer shut
    // down its sending side, or the connection failed).
    virtual long read(int slot, char* buf, std::size_t n) = 0;
    // Up to n bytes from buf: bytes taken (0: the socket buffer is full now), -1 failed.
    virtual long write(int slot, const char* buf, std::size_t n) = 0;
    virtual void close(int slot) = 0;
};

// "A.B.C.D:PORT" -> address (host order) and port; false (nothing written) on anything else.
bool parseIpv4Port(const char* text, std::uint32_t& addr, std::uint16_t& port);
// "A.B.C.D" -> address (host order).
bool parseIpv4(const char* text, std::size_t len, std::uint32_t& addr);

class TcpServer final : public StreamServer {
public:
    TcpServer();
    ~TcpServer();
    TcpServer(const TcpServer&) = delete;
    TcpServer& operator=(const TcpServer&) = delete;

    // Binds and listens (non-blocking, SO_REUSEADDR). Port 0 picks a free port (see port()).
    // Invalid: already listening; Fault: the socket calls failed (lastErrno()).
    Status listen(std::uint32_t addr, std::uint16_t port);
    std::uint16_t port() const { return m_port; }
    int lastErrno() const { return m_errno; }
    void shutdown();  // closes every connection and the listening socket

    int accept(std::uint32_t& peer_ipv4) override;
    long read(int slot, char* buf, std::size_t n) override;
    long write(int slot, const char* buf, std::size_t n) override;
    void close(int slot) override;

private:
    int m_listen = -1;
    std::uint16_t m_port = 0;
    int m_errno = 0;
    std::array<int, kMaxStreamSlots> m_fd;
};

}  // namespace hal
