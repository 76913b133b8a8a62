#include "hal/tcp_server.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>

namespace hal {

TcpServer::TcpServer() { m_fd.fill(-1); }
TcpServer::~TcpServer() { shutdown(); }

Status TcpServer::listen(std::uint32_t addr, std::uint16_t port) {
    if (m_listen >= 0) return Status::Invalid;
    int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) { m_errno = errno; return Status::Fault; }
    int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_addr.s_addr = htonl(addr);
    sa.sin_port = htons(port);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0 || ::listen(fd, 16) != 0) {
        m_errno = errno;
        ::close(fd);
        return Status::Fault;
    }
    socklen_t sl = sizeof sa;
    if (::getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &sl) == 0) m_port = ntohs(sa.sin_port);
    m_listen = fd;
    return Status::Ok;
}

void TcpServer::shutdown() {
    for (int i = 0; i < kMaxStreamSlots; ++i) close(i);
    if (m_listen >= 0) ::close(m_listen);
    m_listen = -1;
}

int TcpServer::accept(std::uint32_t& peer_ipv4) {
    if (m_listen < 0) return -1;
    sockaddr_in sa{};
    socklen_t sl = sizeof sa;
    int fd = ::accept4(m_listen, reinterpret_cast<sockaddr*>(&sa), &sl, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return -1;  // EAGAIN (nothing pending) or a connection that failed before accept
    int slot = -1;
    for (int i = 0; i < kMaxStreamSlots && slot < 0; ++i)
        if (m_fd[i] < 0) slot = i;
    if (slot < 0 || sa.sin_family != AF_INET) {  // no room: refuse rather than let the backlog fill
        ::close(fd);
        return -1;
    }
    int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    m_fd[slot] = fd;
    peer_ipv4 = ntohl(sa.sin_addr.s_addr);
    return slot;
}

long TcpServer::read(int slot, char* buf, std::size_t n) {
    if (slot < 0 || slot >= kMaxStreamSlots || m_fd[slot] < 0) return -1;
    ssize_t r = ::recv(m_fd[slot], buf, n, MSG_DONTWAIT);
    if (r > 0) return static_cast<long>(r);
    if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return 0;
    return -1;  // 0: orderly close by the peer; other errors: the connection is gone
}

long TcpServer::write(int slot, const char* buf, std::size_t n) {
    if (slot < 0 || slot >= kMaxStreamSlots || m_fd[slot] < 0) return -1;
    if (n == 0) return 0;
    ssize_t r = ::send(m_fd[slot], buf, n, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (r >= 0) return static_cast<long>(r);
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return 0;
    return -1;
}

void TcpServer::close(int slot) {
    if (slot < 0 || slot >= kMaxStreamSlots || m_fd[slot] < 0) return;
    ::close(m_fd[slot]);
    m_fd[slot] = -1;
}

}  // namespace hal
