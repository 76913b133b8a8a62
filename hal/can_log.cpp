#include "hal/can_log.hpp"

namespace hal {

namespace {
const char kHex[] = "0123456789ABCDEF";

int hexValue(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

// Writes v as decimal into p (no terminator); returns the number of characters.
std::size_t putDecimal(char* p, std::uint64_t v, int min_digits) {
    char tmp[24];
    int n = 0;
    do {
        tmp[n++] = static_cast<char>('0' + v % 10);
        v /= 10;
    } while (v != 0 && n < 24);
    while (n < min_digits && n < 24) tmp[n++] = '0';
    for (int i = 0; i < n; ++i) p[i] = tmp[n - 1 - i];
    return static_cast<std::size_t>(n);
}
}  // namespace

std::size_t formatCanLogLine(char* buf, std::size_t size, std::int64_t timestamp_ns, const char* iface,
                             const CanFrame& f) {
    if (size < kCanLogLineMax || f.dlc > 8) return 0;
    char* p = buf;
    const std::uint64_t t = timestamp_ns < 0 ? 0u : static_cast<std::uint64_t>(timestamp_ns);
    *p++ = '(';
    p += putDecimal(p, t / 1000000000u, 1);
    *p++ = '.';
    p += putDecimal(p, (t % 1000000000u) / 1000u, 6);
    *p++ = ')';
    *p++ = ' ';
    for (int i = 0; i < 16 && iface && iface[i]; ++i) *p++ = iface[i];
    *p++ = ' ';
    if (f.isError() || f.isExt()) {
        const std::uint32_t id = f.isError() ? (f.id & (CanFrame::kExtMask | CanFrame::kErrFlag)) : f.cobId();
        for (int s = 28; s >= 0; s -= 4) *p++ = kHex[(id >> s) & 0xF];
    } else {
        const std::uint32_t id = f.cobId();
        for (int s = 8; s >= 0; s -= 4) *p++ = kHex[(id >> s) & 0xF];
    }
    *p++ = '#';
    if (f.isRtr() && !f.isError()) {
        *p++ = 'R';
        if (f.dlc > 0) *p++ = static_cast<char>('0' + f.dlc);
    } else {
        for (int i = 0; i < f.dlc; ++i) {
            *p++ = kHex[f.data[static_cast<std::size_t>(i)] >> 4];
            *p++ = kHex[f.data[static_cast<std::size_t>(i)] & 0xF];
        }
    }
    *p++ = '\n';
    *p = '\0';
    return static_cast<std::size_t>(p - buf);
}

bool parseCanLogLine(const char* line, std::size_t len, CanLogEntry& out) {
    while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r')) --len;
    std::size_t i = 0;
    if (len < 1 || line[i++] != '(') return false;
    std::uint64_t sec = 0, usec = 0;
    std::size_t digits = 0;
    while (i < len && line[i] >= '0' && line[i] <= '9') {
        if (++digits > 12) return false;
        sec = sec * 10 + static_cast<std::uint64_t>(line[i++] - '0');
    }
    if (digits == 0 || i >= len || line[i++] != '.') return false;
    digits = 0;
    while (i < len && line[i] >= '0' && line[i] <= '9') {
        if (++digits > 6) return false;
        usec = usec * 10 + static_cast<std::uint64_t>(line[i++] - '0');
    }
    if (digits != 6 || i + 1 >= len || line[i] != ')' || line[i + 1] != ' ') return false;
    i += 2;
    CanLogEntry e;
    e.timestamp_ns = static_cast<std::int64_t>(sec * 1000000000u + usec * 1000u);
    std::size_t n = 0;
    while (i < len && line[i] != ' ') {
        if (n == 16) return false;
        e.iface[n++] = line[i++];
    }
    if (n == 0 || i >= len) return false;
    ++i;
    std::size_t id_start = i;
    std::uint32_t id = 0;
    while (i < len && line[i] != '#') {
        const int h = hexValue(line[i++]);
        if (h < 0 || i - id_start > 8) return false;
        id = (id << 4) | static_cast<std::uint32_t>(h);
    }
    const std::size_t id_len = i - id_start;
    if (i >= len || (id_len != 3 && id_len != 8)) return false;
    ++i;  // '#'
    CanFrame f;
    if (id_len == 3) {
        if (id > CanFrame::kStdMask) return false;
        f.id = id;
    } else if (id & CanFrame::kErrFlag) {
        if (id & ~(CanFrame::kErrFlag | CanFrame::kExtMask)) return false;
        f.id = id;
    } else {
        if (id > CanFrame::kExtMask) return false;
        f.id = id | CanFrame::kExtFlag;
    }
    if (i < len && line[i] == 'R') {
        if (f.isError()) return false;
        f.id |= CanFrame::kRtrFlag;
        ++i;
        if (i < len) {
            if (i + 1 != len || line[i] < '0' || line[i] > '8') return false;
            f.dlc = static_cast<std::uint8_t>(line[i] - '0');
        }
    } else {
        const std::size_t rest = len - i;
        if (rest % 2 != 0 || rest > 16) return false;
        for (std::size_t k = 0; k < rest / 2; ++k) {
            const int hi = hexValue(line[i + 2 * k]), lo = hexValue(line[i + 2 * k + 1]);
            if (hi < 0 || lo < 0) return false;
            f.data[k] = static_cast<std::uint8_t>(hi * 16 + lo);
        }
        f.dlc = static_cast<std::uint8_t>(rest / 2);
    }
    e.frame = f;
    out = e;
    return true;
}

void CanLogWriter::write(std::int64_t timestamp_ns, const char* iface, const CanFrame& f) {
    char buf[kCanLogLineMax];
    const std::size_t n = formatCanLogLine(buf, sizeof buf, timestamp_ns, iface, f);
    if (n == 0 || !m_f || std::fwrite(buf, 1, n, m_f) != n) {
        ++m_errors;
        return;
    }
    ++m_lines;
}

void CanLogWriter::flush() {
    if (m_f) std::fflush(m_f);
}

CanTx LoggingCanBus::send(const CanFrame& f) {
    const CanTx r = m_inner.send(f);
    if (r == CanTx::Sent) m_log.write(m_now ? m_now() : 0, m_inner.name(), f);
    return r;
}

bool LoggingCanBus::receive(CanRxFrame& out) {
    if (!m_inner.receive(out)) return false;
    m_log.write(out.timestamp_ns, m_inner.name(), out.frame);
    return true;
}

}  // namespace hal
