// CAN frame logging in can-utils' log format, the lines `candump -l` writes and `canplayer` reads:
// "(1700000000.123456) can0 123#DEADBEEF" (29-bit ids as 8 hex digits, error frames with the error flag,
// RTR as "#R"). Formatter, parser, a FILE* writer, and hal::LoggingCanBus (logs what passes a bus).
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include "hal/can.hpp"

namespace hal {

// Longest line: "(" 20 digits "." 6 ") " iface(16) " " 8 "#" 16 + newline + NUL.
constexpr std::size_t kCanLogLineMax = 96;

// Formats one line (with a trailing '\n') into buf; returns its length, 0 when buf is too small.
// timestamp_ns is UTC; iface is truncated to 16 characters.
std::size_t formatCanLogLine(char* buf, std::size_t size, std::int64_t timestamp_ns, const char* iface,
                             const CanFrame& f);

struct CanLogEntry {
    std::int64_t timestamp_ns = 0;
    char iface[17] = {};
    CanFrame frame;
};

// Parses one line (the trailing newline optional). False for anything malformed (then out is unchanged).
bool parseCanLogLine(const char* line, std::size_t len, CanLogEntry& out);

// Appends lines to a stdio stream (buffered; flush() before reading the file elsewhere).
class CanLogWriter {
public:
    explicit CanLogWriter(std::FILE* f) : m_f(f) {}
    void write(std::int64_t timestamp_ns, const char* iface, const CanFrame& f);
    void flush();
    std::uint64_t lines() const { return m_lines; }
    std::uint32_t errors() const { return m_errors; }

private:
    std::FILE* m_f;
    std::uint64_t m_lines = 0;
    std::uint32_t m_errors = 0;
};

// A CanBus that logs every frame received and every frame sent (with the given clock's UTC for sends)
// through to the wrapped bus.
class LoggingCanBus final : public CanBus {
public:
    LoggingCanBus(CanBus& inner, CanLogWriter& log, std::int64_t (*utc_now_ns)())
        : m_inner(inner), m_log(log), m_now(utc_now_ns) {}
    CanTx send(const CanFrame& f) override;
    bool receive(CanRxFrame& out) override;
    CanBusState state() const override { return m_inner.state(); }
    const CanBusStats& stats() const override { return m_inner.stats(); }
    const char* name() const override { return m_inner.name(); }

private:
    CanBus& m_inner;
    CanLogWriter& m_log;
    std::int64_t (*m_now)();
};

}  // namespace hal
