#include "firmware/event_log.hpp"

#include <time.h>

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

void EventLog::drainLoop() {
    const timespec pause{0, 20'000'000};  // 20 ms: a line shows within a few cycles
    while (m_run.load(std::memory_order_acquire)) {
        drain();
        (void)nanosleep(&pause, nullptr);  // woken early by a signal: drains sooner, harmless
    }
    drain();
}

void* EventLog::drainMain(void* self) {
    static_cast<EventLog*>(self)->drainLoop();
    return nullptr;
}

bool EventLog::startThread(const RtSettings& rt, char* why, std::size_t cap) {
    if (m_run.exchange(true)) return true;
    if (startHelperThread(m_thread, &EventLog::drainMain, this, rt, "hexacu-log", why, cap)) return true;
    m_run.store(false);
    return false;
}

void EventLog::stop() {
    if (m_run.exchange(false)) (void)pthread_join(m_thread, nullptr);  // joinable: started by startThread
    drain();
}

}  // namespace fw
