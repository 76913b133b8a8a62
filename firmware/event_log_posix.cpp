// fw::EventLog's drain thread (a helper thread: fw::startHelperThread, nanosleep): the POSIX half of
// the event log. A board without threads drains the ring itself (EventLog::drain, firmware/event_log.cpp).
#include "firmware/event_log.hpp"
#include "firmware/rt_thread.hpp"

namespace fw {

void EventLog::drainLoop() {
    while (m_run.load(std::memory_order_acquire)) {
        drain();
        helperPause(20'000'000);  // 20 ms: a line shows within a few cycles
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
