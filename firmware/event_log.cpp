#include "firmware/event_log.hpp"

#include <cstdarg>

namespace fw {

void EventLog::post(Stream s, const char* fmt, ...) {
    const std::size_t head = m_head.load(std::memory_order_relaxed);
    if (head - m_tail.load(std::memory_order_acquire) >= kLines) {
        m_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
    }
    Line& l = m_lines[head % kLines];
    l.stream = s;
    va_list ap;
    va_start(ap, fmt);
    (void)std::vsnprintf(l.text, sizeof l.text, fmt, ap);  // truncated to kLineChars: still one line
    va_end(ap);
    m_head.store(head + 1, std::memory_order_release);
}

void EventLog::drain() {
    const std::size_t head = m_head.load(std::memory_order_acquire);
    std::size_t tail = m_tail.load(std::memory_order_relaxed);
    bool out = false;
    for (; tail != head; ++tail) {
        const Line& l = m_lines[tail % kLines];
        std::FILE* f = l.stream == Stream::Err ? stderr : stdout;
        (void)std::fprintf(f, "%s%s\n", m_prefix, l.text);  // a console line lost is not worth a stop
        out = out || f == stdout;
        m_tail.store(tail + 1, std::memory_order_release);
    }
    if (out) (void)std::fflush(stdout);
}

}  // namespace fw
