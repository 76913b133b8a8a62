// hal::parseIpv4 and hal::parseIpv4Port (declared in hal/tcp_server.hpp): plain text parsing, no
// sockets, so the TCS server's allowlist builds on every target, the POSIX TCP server's or not.
#include <cstring>

#include "hal/tcp_server.hpp"

namespace hal {

bool parseIpv4(const char* text, std::size_t len, std::uint32_t& addr) {
    std::uint32_t a = 0;
    int parts = 0;
    std::size_t i = 0;
    while (parts < 4) {
        std::uint32_t v = 0;
        std::size_t digits = 0;
        while (i < len && text[i] >= '0' && text[i] <= '9' && digits < 4) {
            v = v * 10 + static_cast<std::uint32_t>(text[i] - '0');
            ++i;
            ++digits;
        }
        if (digits == 0 || digits > 3 || v > 255) return false;
        a = (a << 8) | v;
        ++parts;
        if (parts < 4) {
            if (i >= len || text[i] != '.') return false;
            ++i;
        }
    }
    if (i != len) return false;
    addr = a;
    return true;
}

bool parseIpv4Port(const char* text, std::uint32_t& addr, std::uint16_t& port) {
    if (!text) return false;
    const char* colon = std::strrchr(text, ':');
    if (!colon) return false;
    std::uint32_t a = 0;
    if (!parseIpv4(text, static_cast<std::size_t>(colon - text), a)) return false;
    const char* p = colon + 1;
    std::uint32_t v = 0;
    std::size_t digits = 0;
    for (; *p; ++p, ++digits) {
        if (*p < '0' || *p > '9' || digits >= 5) return false;
        v = v * 10 + static_cast<std::uint32_t>(*p - '0');
    }
    if (digits == 0 || v > 65535) return false;
    addr = a;
    port = static_cast<std::uint16_t>(v);
    return true;
}

}  // namespace hal
