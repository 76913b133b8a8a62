// fw::EventLog's drain thread (std::thread, nanosleep): the POSIX half of the event log. A board
// without threads drains the ring itself (EventLog::drain, firmware/event_log.cpp).
#include <time.h>

#include "firmware/event_log.hpp"

namespace fw {

void EventLog::drainLoop() {
    const timespec pause{0, 20'000'000};  // 20 ms: a line shows within a few cycles
    while (m_run.load(std::memory_order_acquire)) {
        drain();
        (void)nanosleep(&pause, nullptr);  // woken early by a signal: drains sooner, harmless
    }
    drain();
}

void EventLog::startThread() {
    if (m_run.exchange(true)) return;
    m_thread = std::thread([this] { drainLoop(); });
}

void EventLog::stop() {
    if (m_run.exchange(false)) m_thread.join();
    drain();
}

}  // namespace fw
