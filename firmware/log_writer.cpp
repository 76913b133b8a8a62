#include "firmware/log_writer.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>

namespace fw {

namespace {
constexpr int kIersPeriodPasses = 50;  // 1 s at 20 ms a pass
constexpr std::int64_t kNsPerDay = 86'400'000'000'000;
}  // namespace

void formatUtc(std::int64_t utc_ns, char* buf, std::size_t cap) {
    std::int64_t s = utc_ns / 1000000000, ns = utc_ns % 1000000000;
    if (ns < 0) {
        ns += 1000000000;
        --s;
    }
    const time_t t = static_cast<time_t>(s);
    struct tm tm;
    if (!gmtime_r(&t, &tm)) {
        std::snprintf(buf, cap, "%" PRId64 ".%06ld", s, static_cast<long>(ns / 1000));
        return;
    }
    std::snprintf(buf, cap, "%04d-%02d-%02dT%02d:%02d:%02d.%06ldZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                  tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<long>(ns / 1000));
}

bool LogSettings::valid(char* why, std::size_t cap) const {
    if (max_bytes < kMinBytes || max_bytes > kMaxBytes) {
        std::snprintf(why, cap, "log size %" PRIu64 " bytes is outside %" PRIu64 "..%" PRIu64, max_bytes, kMinBytes,
                      kMaxBytes);
        return false;
    }
    if (files < kMinFiles || files > kMaxFiles) {
        std::snprintf(why, cap, "log files %d is outside %d..%d", files, kMinFiles, kMaxFiles);
        return false;
    }
    return true;
}

// ---- RotatingFile ----------------------------------------------------------------------------

bool RotatingFile::open(const char* dir, const char* name, std::uint64_t max_bytes, int files, char* why,
                        std::size_t cap) {
    close();
    const int n = std::snprintf(m_path, sizeof m_path, "%s/%s", dir, name);
    if (n < 0 || static_cast<std::size_t>(n) >= sizeof m_path - 8) {
        std::snprintf(why, cap, "log directory name too long: '%.60s...'", dir);
        return false;
    }
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        std::snprintf(why, cap, "log directory '%s': %s", dir, errno ? std::strerror(errno) : "not a directory");
        return false;
    }
    m_fd = ::open(m_path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (m_fd < 0) {
        std::snprintf(why, cap, "cannot open log '%s': %s", m_path, std::strerror(errno));
        return false;
    }
    if (fstat(m_fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        std::snprintf(why, cap, "log '%s' is not a regular file", m_path);
        close();
        return false;
    }
    m_bytes = static_cast<std::uint64_t>(st.st_size);
    m_max = max_bytes;
    m_files = files;
    return true;
}

void RotatingFile::close() {
    if (m_fd >= 0) (void)::close(m_fd);  // every write already reached the kernel
    m_fd = -1;
}

// NAME.(files-2) -> NAME.(files-1) ... NAME -> NAME.1, then a new NAME. The oldest is replaced.
bool RotatingFile::rotate() {
    char from[sizeof m_path + 16], to[sizeof m_path + 16];
    for (int k = m_files - 2; k >= 1; --k) {
        std::snprintf(from, sizeof from, "%.470s.%d", m_path, k);
        std::snprintf(to, sizeof to, "%.470s.%d", m_path, k + 1);
        if (::rename(from, to) != 0 && errno != ENOENT) ++m_errors;
    }
    std::snprintf(to, sizeof to, "%.470s.1", m_path);
    (void)::close(m_fd);
    m_fd = -1;
    if (::rename(m_path, to) != 0) ++m_errors;
    m_fd = ::open(m_path, O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644);
    m_bytes = 0;
    ++m_rotations;
    return m_fd >= 0;
}

bool RotatingFile::write(const char* text, std::size_t n, bool sync) {
    if (m_fd < 0) {
        ++m_errors;
        return false;
    }
    if (m_bytes > 0 && m_bytes + n > m_max && !rotate()) {
        ++m_errors;
        return false;
    }
    std::size_t done = 0;
    for (int attempt = 0; done < n && attempt < 8; ++attempt) {  // short writes and signals, bounded
        const ssize_t w = ::write(m_fd, text + done, n - done);
        if (w > 0) done += static_cast<std::size_t>(w);
        else if (w < 0 && errno != EINTR) break;
    }
    m_bytes += done;
    if (done != n) {
        ++m_errors;
        return false;
    }
    if (sync && ::fdatasync(m_fd) != 0) ++m_errors;
    return true;
}

// ---- LogWriter -------------------------------------------------------------------------------

bool LogWriter::open(const LogSettings& s, char* why, std::size_t cap) {
    if (!s.valid(why, cap)) return false;
    // glibc's first time conversion (gmtime_r too) reads TZ and keeps its name on the heap: done here,
    // before the loop's allocation trap is armed (without it the writer's first stamp aborts the loop).
    char stamp[40];
    formatUtc(0, stamp, sizeof stamp);
    if (!m_ev.open(s.dir, "events.log", s.max_bytes, s.files, why, cap)) return false;
    if (!m_tlm.open(s.dir, "telemetry.log", s.max_bytes, s.files, why, cap)) return false;
    m_open = true;
    return true;
}

void LogWriter::attachIers(IersFile* file, EopFeed* feed, const hal::Clock* clock) {
    m_iers = file;
    m_feed = feed;
    m_clock = clock;
    if (m_iers && m_feed && m_clock && m_iers->loaded()) {
        const std::int64_t utc = m_clock->utcNs();
        m_feed->publish(eopWindow(m_iers->table(), utc));
        m_published_day = utc / kNsPerDay;
    }
}

void LogWriter::writeEvent(std::int64_t utc_ns, const char* text, bool sync) {
    if (!m_open) return;
    char buf[EventLog::kLineChars + 48];
    char when[40];
    formatUtc(utc_ns, when, sizeof when);
    int n = std::snprintf(buf, sizeof buf, "%s %s\n", when, text);
    if (n < 0) return;
    if (static_cast<std::size_t>(n) >= sizeof buf) {
        n = static_cast<int>(sizeof buf - 1);
        buf[n - 1] = '\n';
    }
    (void)m_ev.write(buf, static_cast<std::size_t>(n), sync);  // a failed write is counted in errors()
}

void LogWriter::line(EventLog::Stream s, bool durable, std::int64_t utc_ns, const char* text) {
    (void)s;
    writeEvent(utc_ns, text, durable);
}

void LogWriter::drainTelemetry() {
    const std::size_t head = m_head.load(std::memory_order_acquire);
    std::size_t tail = m_tail.load(std::memory_order_relaxed);
    char buf[tcs::kMaxReply];
    for (; tail != head; ++tail) {
        if (m_open) {
            std::size_t n = tcs::formatStatus(buf, sizeof buf, "TLM", m_ring[tail % kTelemetry]);
            if (n >= 2 && buf[n - 2] == '\r') {  // a file line ends in \n only
                buf[n - 2] = '\n';
                --n;
            }
            (void)m_tlm.write(buf, n, false);
        }
        m_tail.store(tail + 1, std::memory_order_release);
    }
}

void LogWriter::pollIers() {
    if (!m_iers || !m_feed || !m_clock) return;
    char msg[EopTable::kErrorBytes];
    const IersFile::Poll p = m_iers->poll(msg);
    const std::int64_t utc = m_clock->utcNs();
    if (p != IersFile::Poll::Unchanged) {
        const char* what = p == IersFile::Poll::Loaded    ? "IERS file read"
                           : p == IersFile::Poll::Missing ? "warning: IERS file missing, the values in use stay"
                                                          : "warning: IERS file not taken, the values in use stay";
        char line[EopTable::kErrorBytes + 64];
        std::snprintf(line, sizeof line, "%s: %s", what, msg);
        writeEvent(utc, line, p != IersFile::Poll::Loaded);
        std::fprintf(stderr, "hexacu: %s\n", line);  // this thread owns no console line order: stderr
    }
    const std::int64_t day = utc / kNsPerDay;
    if (m_iers->loaded() && (p == IersFile::Poll::Loaded || day != m_published_day)) {
        m_feed->publish(eopWindow(m_iers->table(), utc));
        m_published_day = day;
    }
}

void LogWriter::drainOnce() {
    m_events.drain();  // console lines, and every line into line() above
    drainTelemetry();
    if (m_pass++ % kIersPeriodPasses == 0) pollIers();
}

void* LogWriter::threadMain(void* self) {
    auto* w = static_cast<LogWriter*>(self);
    while (w->m_run.load(std::memory_order_acquire)) {
        w->drainOnce();
        helperPause(20'000'000);  // 20 ms, away from the loop's wake-ups
    }
    w->m_events.drain();
    w->drainTelemetry();
    return nullptr;
}

bool LogWriter::start(const RtSettings& rt, char* why, std::size_t cap) {
    if (m_run.exchange(true)) return true;
    if (startHelperThread(m_thread, &LogWriter::threadMain, this, rt, "hexacu-logw", why, cap)) return true;
    m_run.store(false);
    return false;
}

void LogWriter::stop() {
    if (m_run.exchange(false)) (void)pthread_join(m_thread, nullptr);  // joinable: started by start
}

}  // namespace fw
