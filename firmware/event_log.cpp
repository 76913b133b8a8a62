#include "firmware/event_log.hpp"

#include <cstdarg>
#include "textio/number.hpp"

namespace fw {

void EventLog::postv(Stream s, bool durable, const char* fmt, va_list ap) {
    const std::size_t head = m_head.load(std::memory_order_relaxed);
    if (head - m_tail.load(std::memory_order_acquire) >= kLines) {
        m_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
    }
    Line& l = m_lines[head % kLines];
    l.stream = s;
    l.durable = durable;
    l.utc_ns = m_clock ? m_clock->utcNs() : 0;
    (void)textio::vformat(l.text, sizeof l.text, fmt, ap);  // truncated to kLineChars: still one line
    m_head.store(head + 1, std::memory_order_release);
}

void EventLog::post(Stream s, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    postv(s, false, fmt, ap);
    va_end(ap);
}

void EventLog::postDurable(Stream s, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    postv(s, true, fmt, ap);
    va_end(ap);
}

void EventLog::drain() {
    const std::size_t head = m_head.load(std::memory_order_acquire);
    std::size_t tail = m_tail.load(std::memory_order_relaxed);
    bool out = false;
    for (; tail != head; ++tail) {
        const Line& l = m_lines[tail % kLines];
        if (m_sink) m_sink->line(l.stream, l.durable, l.utc_ns, l.text);
        if (l.stream != Stream::File) {
            std::FILE* f = l.stream == Stream::Err ? stderr : stdout;
            (void)std::fprintf(f, "%s%s\n", m_prefix, l.text);  // a console line lost is not worth a stop
            out = out || f == stdout;
        }
        m_tail.store(tail + 1, std::memory_order_release);
    }
    if (out) (void)std::fflush(stdout);
}

}  // namespace fw
