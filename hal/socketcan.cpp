#include "hal/socketcan.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

namespace hal {

static_assert(CanFrame::kExtFlag == CAN_EFF_FLAG && CanFrame::kRtrFlag == CAN_RTR_FLAG &&
                  CanFrame::kErrFlag == CAN_ERR_FLAG,
              "hal::CanFrame flags are the SocketCAN ones");
static_assert(can_err::kBusOff == CAN_ERR_BUSOFF && can_err::kCtrl == CAN_ERR_CRTL &&
                  can_err::kCtrlRxPassive == CAN_ERR_CRTL_RX_PASSIVE && can_err::kRestarted == CAN_ERR_RESTARTED,
              "hal::can_err mirrors <linux/can/error.h>");

SocketCan::~SocketCan() { close(); }

void SocketCan::close() {
    if (m_fd >= 0) ::close(m_fd);
    m_fd = -1;
}

void SocketCan::setError(const char* what, int err) {
    std::snprintf(m_error, sizeof m_error, "%s %s: %s", what, m_name, std::strerror(err));
}

Status SocketCan::open(const char* ifname) {
    close();
    std::snprintf(m_name, sizeof m_name, "%s", ifname ? ifname : "");
    if (!ifname || !*ifname || std::strlen(ifname) >= IFNAMSIZ) {
        std::snprintf(m_error, sizeof m_error, "bad CAN interface name '%s'", ifname ? ifname : "");
        return Status::Invalid;
    }
    const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        const int e = errno;
        setError("socket(PF_CAN) for", e);
        return (e == EAFNOSUPPORT || e == EPROTONOSUPPORT) ? Status::Unsupported : Status::Fault;
    }
    struct ifreq ifr;
    std::memset(&ifr, 0, sizeof ifr);
    std::memcpy(ifr.ifr_name, ifname, std::strlen(ifname));
    if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        const int e = errno;
        setError("no such CAN interface", e);
        ::close(fd);
        return e == ENODEV ? Status::NotReady : Status::Invalid;  // NotReady: may appear later (USB, module)
    }
    const can_err_mask_t err_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED |
                                    CAN_ERR_BUSERROR | CAN_ERR_ACK | CAN_ERR_PROT;
    const int one = 1;
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0 ||
        ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0) {
        setError("setsockopt on", errno);
        ::close(fd);
        return Status::Fault;
    }
    (void)::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);  // drop counter: optional
    struct sockaddr_can addr;
    std::memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (::bind(fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof addr) < 0) {
        setError("bind", errno);
        ::close(fd);
        return Status::Fault;
    }
    m_fd = fd;
    m_state = CanBusState::ErrorActive;
    m_error[0] = '\0';
    return Status::Ok;
}

Status SocketCan::setFilters(const CanFilter* filters, std::size_t n) {
    if (m_fd < 0) return Status::NotReady;
    if (n > 32) return Status::Invalid;
    struct can_filter f[32];
    for (std::size_t i = 0; i < n; ++i) {
        f[i].can_id = filters[i].id;
        f[i].can_mask = filters[i].mask | CAN_EFF_FLAG | CAN_RTR_FLAG;  // data frames of that id kind only
    }
    if (::setsockopt(m_fd, SOL_CAN_RAW, CAN_RAW_FILTER, n ? f : nullptr, static_cast<socklen_t>(n * sizeof f[0])) < 0) {
        setError("CAN_RAW_FILTER on", errno);
        return Status::Fault;
    }
    return Status::Ok;
}

CanTx SocketCan::send(const CanFrame& f) {
    if (m_fd < 0 || f.dlc > 8 || f.isError()) {
        ++m_stats.tx_errors;
        return CanTx::Error;
    }
    struct can_frame cf;
    std::memset(&cf, 0, sizeof cf);
    cf.can_id = f.id;
    cf.can_dlc = f.dlc;
    std::memcpy(cf.data, f.data.data(), 8);
    const ssize_t n = ::write(m_fd, &cf, sizeof cf);
    if (n == static_cast<ssize_t>(sizeof cf)) {
        ++m_stats.tx_frames;
        if (m_link_down) {  // the interface is up again: the kernel started the controller error active
            m_link_down = false;
            m_state = CanBusState::ErrorActive;
        }
        return CanTx::Sent;
    }
    if (n < 0 && (errno == ENOBUFS || errno == EAGAIN || errno == EWOULDBLOCK)) {
        ++m_stats.tx_queue_full;
        return CanTx::QueueFull;
    }
    ++m_stats.tx_errors;
    if (n < 0 && errno == ENETDOWN) linkDown();
    return CanTx::Error;
}

// The interface is administratively down (the controller in reset: it neither sends nor receives). A
// write gets ENETDOWN while it stays down; the socket stays bound and works again once it is up.
void SocketCan::linkDown() {
    if (m_state != CanBusState::BusOff) ++m_stats.bus_off_events;
    m_state = CanBusState::BusOff;
    m_link_down = true;
}

bool SocketCan::receive(CanRxFrame& out) {
    if (m_fd < 0) return false;
    struct can_frame cf;
    struct iovec iov;
    iov.iov_base = &cf;
    iov.iov_len = sizeof cf;
    alignas(struct cmsghdr) char ctrl[CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
    struct msghdr msg;
    std::memset(&msg, 0, sizeof msg);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl;
    msg.msg_controllen = sizeof ctrl;
    for (int attempt = 0; attempt < 4; ++attempt) {  // bounded: skips frames too short to be CAN frames
        const ssize_t n = ::recvmsg(m_fd, &msg, MSG_DONTWAIT);
        if (n < 0) {  // EAGAIN: nothing waiting; ENETDOWN (once, when the interface went down)
            if (errno == ENETDOWN) linkDown();
            return false;
        }
        if (n != static_cast<ssize_t>(sizeof cf) || cf.can_dlc > 8) continue;
        std::int64_t ts = 0;
        for (struct cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
            if (c->cmsg_level != SOL_SOCKET) continue;
            if (c->cmsg_type == SCM_TIMESTAMPNS) {
                struct timespec t;
                std::memcpy(&t, CMSG_DATA(c), sizeof t);
                ts = static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
            } else if (c->cmsg_type == SO_RXQ_OVFL) {
                std::uint32_t drops = 0;
                std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
                if (drops != m_last_drops) m_stats.rx_overruns += drops - m_last_drops;
                m_last_drops = drops;
            }
        }
        out.frame.id = cf.can_id;
        out.frame.dlc = cf.can_dlc;
        std::memcpy(out.frame.data.data(), cf.data, 8);
        out.timestamp_ns = ts;
        if (out.frame.isError()) applyErrorFrame(out.frame, m_state, m_stats);
        else ++m_stats.rx_frames;
        return true;
    }
    return false;
}

Status openBusPair(const char* spec, SocketCan& can0, SocketCan& can1, char* why, std::size_t cap) {
    char names[64];
    std::snprintf(names, sizeof names, "%s", spec);
    char* comma = std::strchr(names, ',');
    if (!comma) {
        std::snprintf(why, cap, "--bus needs two interfaces, CAN0,CAN1: '%s'", spec);
        return Status::Invalid;
    }
    *comma = '\0';
    Status s = can0.open(names);
    if (s != Status::Ok) {
        std::snprintf(why, cap, "%s", can0.errorText());
        return s;
    }
    s = can1.open(comma + 1);
    if (s != Status::Ok) {
        std::snprintf(why, cap, "%s", can1.errorText());
        can0.close();
    }
    return s;
}

}  // namespace hal
