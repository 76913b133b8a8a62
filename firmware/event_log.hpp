// fw::EventLog: the console lines of the application lifecycle (boot, commands, faults, bus events),
// written by the 5 ms loop into a bounded ring and printed by a thread that is not real-time, so the
// loop never blocks on a terminal or a file. One writer (the loop), one reader (the drain thread).
// With a sink (fw::LogWriter) every line also goes to the log files, stamped with the UTC of its post;
// Stream::File lines go there only, durable lines (faults, mode changes, clock steps) are synced.
#pragma once
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdarg>
#include <cstdio>
#include "firmware/rt_thread.hpp"
#include <cstdarg>
#include "hal/clock.hpp"

namespace fw {

class EventLog {
public:
    enum class Stream : std::uint8_t { Out, Err, File };
    static constexpr std::size_t kLines = 256;   // a full ring drops new lines (counted), never waits
    static constexpr std::size_t kLineChars = 240;

    // Where drained lines go besides the console (called by the drain thread).
    class Sink {
    public:
        virtual void line(Stream s, bool durable, std::int64_t utc_ns, const char* text) = 0;

    protected:
        ~Sink() = default;
    };

    // prefix: printed before every line ("hexacu: "); a string literal.
    explicit EventLog(const char* prefix) : m_prefix(prefix) {}
    EventLog(const EventLog&) = delete;
    EventLog& operator=(const EventLog&) = delete;
    ~EventLog() { stop(); }

    // From the loop: one line (printf format, no newline), no heap, no system call.
    void post(Stream s, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
    // The same, synced to disk by the sink before it takes the next line (faults, mode changes).
    void postDurable(Stream s, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
    // Before the loop starts: the clock that stamps lines (UTC) and the sink (nullptr: console only).
    void setClock(const hal::Clock* clock) { m_clock = clock; }
    void setSink(Sink* sink) { m_sink = sink; }
    std::uint32_t dropped() const { return m_dropped.load(std::memory_order_relaxed); }

    // Prints every line queued so far (the drain thread, or the caller when no thread runs).
    void drain();
    // The drain thread (started before the loop: it allocates its stack), a helper thread of rt
    // (SCHED_OTHER, off the loop's CPU); false with the reason in why. stop() drains what is left.
    bool startThread(const RtSettings& rt, char* why, std::size_t cap);
    void stop();

private:
    struct Line {
        Stream stream = Stream::Out;
        bool durable = false;
        std::int64_t utc_ns = 0;
        char text[kLineChars] = {};
    };
    void drainLoop();
    static void* drainMain(void* self);
    void postv(Stream s, bool durable, const char* fmt, va_list ap);

    const char* m_prefix;
    const hal::Clock* m_clock = nullptr;
    Sink* m_sink = nullptr;
    std::array<Line, kLines> m_lines{};
    std::atomic<std::size_t> m_head{0};  // next to write (loop)
    std::atomic<std::size_t> m_tail{0};  // next to print (drain)
    std::atomic<std::uint32_t> m_dropped{0};
    std::atomic<bool> m_run{false};
    ThreadHandle m_thread{};
};

}  // namespace fw
