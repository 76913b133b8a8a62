// fw::LogWriter: the ACU's log files under the log directory (docs/time.md, "Logs"), written by one
// thread that is not real-time: the event log (fw::EventLog's lines: boot, commands with client and
// reply, mode changes, faults, clock steps, slips and overruns; durable lines fdatasync'ed) in
// events.log, the 10 Hz status records in telemetry.log (the TLM line of docs/icd.md), each a
// fw::RotatingFile of at most max_bytes (NAME, NAME.1 ... NAME.(files-1), the oldest dropped).
// The loop only pushes into bounded rings and never waits: a full ring drops and counts. The same
// thread re-reads the IERS file when it changes and hands the loop the rows around today.
#pragma once
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include "firmware/rt_thread.hpp"
#include "firmware/event_log.hpp"
#include "firmware/iers.hpp"
#include "firmware/iers_file.hpp"
#include "firmware/tcs/tcs_server.hpp"
#include "hal/clock.hpp"

namespace fw {

// Command-line options of hexacu (--log-dir, --log-max-bytes, --log-files).
struct LogSettings {
    const char* dir = nullptr;                   // nullptr: no log files (console only)
    std::uint64_t max_bytes = 16u * 1024 * 1024;  // bytes per file, 4 KiB .. 1 GiB
    int files = 4;                                // per log: the current file and files-1 rotated, 2 .. 100
    static constexpr std::uint64_t kMinBytes = 4096, kMaxBytes = 1ull << 30;
    static constexpr int kMinFiles = 2, kMaxFiles = 100;
    // false with the reason when a value is out of range.
    bool valid(char* why, std::size_t cap) const;
};

// One log file with size-bounded rotation. Writes go straight to the file (write(2), no buffer in
// the process), so what was written survives a kill of the process; sync: fdatasync after it.
class RotatingFile {
public:
    ~RotatingFile() { close(); }
    // Opens (appends to) DIR/NAME; false with the reason.
    bool open(const char* dir, const char* name, std::uint64_t max_bytes, int files, char* why, std::size_t cap);
    // One record (its line end included); rotates first when it would take the file past max_bytes.
    bool write(const char* text, std::size_t n, bool sync);
    void close();
    std::uint64_t bytes() const { return m_bytes; }
    std::uint32_t rotations() const { return m_rotations; }
    std::uint32_t errors() const { return m_errors; }

private:
    bool rotate();
    char m_path[480] = {};
    int m_fd = -1;
    std::uint64_t m_bytes = 0, m_max = 0;
    int m_files = 0;
    std::uint32_t m_rotations = 0, m_errors = 0;
};

class LogWriter final : public EventLog::Sink {
public:
    static constexpr std::size_t kTelemetry = 64;  // records: 6.4 s at 10 Hz

    explicit LogWriter(EventLog& events) : m_events(events) {}
    LogWriter(const LogWriter&) = delete;
    LogWriter& operator=(const LogWriter&) = delete;
    ~LogWriter() { stop(); }

    // Opens DIR/events.log and DIR/telemetry.log (the directory must exist); false with the reason.
    bool open(const LogSettings& s, char* why, std::size_t cap);
    bool isOpen() const { return m_open; }
    // The IERS file the thread re-reads (nullptr: none) and where it hands the rows to the loop.
    void attachIers(IersFile* file, EopFeed* feed, const hal::Clock* clock);

    // From the loop: one status record (dropped and counted when the ring is full).
    void pushTelemetry(const tcs::StatusSnapshot& s);
    // Records lost to full rings: telemetry, plus the event lines (fw::EventLog::dropped).
    std::uint32_t dropped() const { return m_tlm_dropped.load(std::memory_order_relaxed) + m_events.dropped(); }
    std::uint32_t telemetryDropped() const { return m_tlm_dropped.load(std::memory_order_relaxed); }

    // One pass of the thread: the event lines, the telemetry, the IERS file (at most every
    // iers_period_passes passes). Tests call it directly.
    void drainOnce();
    // The thread (20 ms passes), started before the loop; stop() drains what is left.
    // A helper thread (fw::startHelperThread: SCHED_OTHER, off the loop's CPU); false with the reason.
    bool start(const RtSettings& rt, char* why, std::size_t cap);
    void stop();

    const RotatingFile& eventsFile() const { return m_ev; }
    const RotatingFile& telemetryFile() const { return m_tlm; }
    void line(EventLog::Stream s, bool durable, std::int64_t utc_ns, const char* text) override;

private:
    void drainTelemetry();
    void pollIers();
    void writeEvent(std::int64_t utc_ns, const char* text, bool sync);

    EventLog& m_events;
    RotatingFile m_ev, m_tlm;
    bool m_open = false;
    std::array<tcs::StatusSnapshot, kTelemetry> m_ring{};
    std::atomic<std::size_t> m_head{0}, m_tail{0};
    std::atomic<std::uint32_t> m_tlm_dropped{0};
    IersFile* m_iers = nullptr;
    EopFeed* m_feed = nullptr;
    const hal::Clock* m_clock = nullptr;
    std::uint32_t m_pass = 0;
    std::int64_t m_published_day = -1;
    std::atomic<bool> m_run{false};
    static void* threadMain(void* self);
    ThreadHandle m_thread{};
};

// "2026-12-22T00:40:01.123456Z" for UTC ns (buf of at least 32 bytes).
void formatUtc(std::int64_t utc_ns, char* buf, std::size_t cap);

// The loop's side (no file, no wait): a full ring counts the record as dropped. Inline: a board
// without the writer thread (the MCU) links it too.
inline void LogWriter::pushTelemetry(const tcs::StatusSnapshot& s) {
    const std::size_t head = m_head.load(std::memory_order_relaxed);
    if (head - m_tail.load(std::memory_order_acquire) >= kTelemetry) {
        m_tlm_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
    }
    m_ring[head % kTelemetry] = s;
    m_head.store(head + 1, std::memory_order_release);
}


}  // namespace fw
