// fw::tcs::LoopBridge: the TCS server on a helper thread and the controller in the 5 ms loop, joined
// without a lock: two single-producer single-consumer rings (requests thread -> loop, dispositions and
// replies loop -> thread), a third for the event-log lines of the replies (the event log has one
// writer, the loop), the status snapshot the loop publishes each tick through a triple buffer, and the
// local/remote flag. No heap, no system call, neither side ever waits for the other.
//   thread side: BridgeBackend (the server's tcs::Backend: execute() forwards, Exec::Forwarded)
//   loop side:   LoopPump (the lifecycle's tcs::LoopPort: each tick it runs the forwarded request on the
//                real backend, returns its disposition and later its reply, publishes the status)
#pragma once
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "firmware/event_log.hpp"
#include "firmware/tcs/tcs_server.hpp"

namespace fw {
namespace tcs {

// Bounded single-producer single-consumer ring of N slots (N a power of two). push() only from the
// producer, front()/pop() only from the consumer; neither blocks: push is false when full.
template <class T, std::size_t N>
class SpscRing {
    static_assert(N >= 2 && (N & (N - 1)) == 0, "N is a power of two");

public:
    bool push(const T& v) {
        const std::size_t head = m_head.load(std::memory_order_relaxed);
        if (head - m_tail.load(std::memory_order_acquire) >= N) return false;
        m_slot[head & (N - 1)] = v;
        m_head.store(head + 1, std::memory_order_release);
        return true;
    }
    // The oldest entry, nullptr when empty; valid until pop().
    const T* front() const {
        const std::size_t tail = m_tail.load(std::memory_order_relaxed);
        if (m_head.load(std::memory_order_acquire) == tail) return nullptr;
        return &m_slot[tail & (N - 1)];
    }
    bool pop(T& out) {
        const T* f = front();
        if (!f) return false;
        out = *f;
        drop();
        return true;
    }
    void drop() { m_tail.store(m_tail.load(std::memory_order_relaxed) + 1, std::memory_order_release); }
    // Free slots as the producer sees them (the consumer may free more meanwhile, never fewer).
    std::size_t space() const { return N - (m_head.load(std::memory_order_relaxed) - m_tail.load(std::memory_order_acquire)); }
    static constexpr std::size_t capacity() { return N; }

private:
    // The two indices a cache line apart (padding, not alignas: the ring is no over-aligned type, so
    // whatever holds it is allocated and placed as usual).
    std::array<T, N> m_slot{};
    std::atomic<std::size_t> m_head{0};  // next to write (producer)
    char m_pad[64 - sizeof(std::atomic<std::size_t>)] = {};
    std::atomic<std::size_t> m_tail{0};  // next to read (consumer)
};

// The newest complete value from one writer to one reader: three buffers, each owned by one side at
// a time, handed over by one atomic exchange. publish() and read() are wait-free; the reader sees a
// whole value, never half of two.
template <class T>
class TripleBuffer {
public:
    T& back() { return m_buf[m_back]; }  // the writer fills it, then publish()
    void publish() { m_back = m_middle.exchange(static_cast<std::uint8_t>(m_back | kFresh), std::memory_order_acq_rel) & kIndex; }
    // The newest published value (the last one again when nothing new came; T() before any).
    const T& read() {
        if (m_middle.load(std::memory_order_relaxed) & kFresh)
            m_front = m_middle.exchange(m_front, std::memory_order_acq_rel) & kIndex;
        return m_buf[m_front];
    }

private:
    static constexpr std::uint8_t kIndex = 3, kFresh = 4;
    std::array<T, 3> m_buf{};
    std::uint8_t m_back = 0;                   // writer's
    std::uint8_t m_front = 1;                  // reader's
    std::atomic<std::uint8_t> m_middle{2};     // the handed-over one, kFresh when not yet read
};

// What passes between the two sides.
struct BridgeRequest {
    Request req;
    std::int64_t forwarded_ns = 0;  // the thread's CLOCK_MONOTONIC when it forwarded the request
};
struct BridgeReply {
    enum class Kind : std::uint8_t { Done, Pending, Background, Completed, BackgroundDone };
    Kind kind = Kind::Done;
    char text[kMaxReply] = {};  // Done, Completed, BackgroundDone: the reply line
};
struct BridgeLogLine {  // a reply to a command line, for the event log (AcuProgram's reply observer)
    std::uint32_t peer = 0;
    char command[TcsServer::kCommandEcho] = {};
    char reply[128] = {};
};

struct BridgeCounters {
    std::uint64_t requests = 0;        // executed by the loop (Busy retries not counted)
    std::uint32_t busy_retries = 0;    // ticks a request waited because the backend said Busy
    std::uint32_t log_dropped = 0;     // reply log lines lost (ring full)
    std::int64_t max_request_age_ns = 0;  // forwarded (thread's clock) to executed (loop's clock), largest
    std::int64_t sum_request_age_ns = 0;
};

class LoopBridge {
public:
    static constexpr std::size_t kRequests = 4;   // the server forwards one at a time
    static constexpr std::size_t kReplies = 8;    // at most 3 outstanding: a disposition, a reply, a background reply
    static constexpr std::size_t kLogLines = 32;

    SpscRing<BridgeRequest, kRequests> requests;
    SpscRing<BridgeReply, kReplies> replies;
    SpscRing<BridgeLogLine, kLogLines> log_lines;
    TripleBuffer<StatusSnapshot> status;
    std::atomic<bool> remote{true};     // the server's local/remote (thread -> loop)
    std::atomic<bool> serving{false};   // the loop has started to serve the TCS (loop -> thread)
    std::atomic<std::uint32_t> log_dropped{0};
};

// Thread side: the Backend of the server that runs on the helper thread.
class BridgeBackend final : public Backend {
public:
    explicit BridgeBackend(LoopBridge& b) : m_b(b) {}
    // Forwarded (the disposition comes from forwarded()); Busy when the request ring is full.
    // now_ns: the thread's CLOCK_MONOTONIC of the poll (the request's age is measured from it).
    Exec execute(const Request& r, char* reply, std::size_t cap) override;
    Exec forwarded(char* reply, std::size_t cap) override;
    bool completed(char* reply, std::size_t cap) override;
    bool backgroundDone(char* reply, std::size_t cap) override;
    void status(StatusSnapshot& out) override;
    void setNow(std::int64_t now_ns) { m_now_ns = now_ns; }
    // The server's reply observer, through the log ring (false: full, the line is counted as dropped).
    bool postReply(std::uint32_t peer, const char* command, const char* reply, std::size_t len);

private:
    void collect();  // replies in the ring into the three slots below
    LoopBridge& m_b;
    std::int64_t m_now_ns = 0;
    bool m_have_disp = false, m_have_done = false, m_have_bg = false;
    BridgeReply m_disp, m_done, m_bg;
};

// Loop side: what the lifecycle polls each running tick instead of the server.
class LoopPump final : public LoopPort {
public:
    // backend: the controller's (its status published each tick); log: where reply lines go (nullptr:
    // nowhere). The request's age is the loop's now_ns minus the thread's forwarding time: a figure only
    // when the loop's clock is CLOCK_MONOTONIC too (hexacu, rt-check --clock real).
    LoopPump(LoopBridge& b, Backend& backend) : m_b(b), m_backend(backend) {}
    void setLog(EventLog* log) { m_log = log; }
    // Publishes the status, returns the replies of the commands taken, runs the forwarded request.
    void poll(std::int64_t now_ns) override;
    bool remote() const override { return m_b.remote.load(std::memory_order_relaxed); }
    const BridgeCounters& counters() const { return m_count; }
    static constexpr int kLogLinesPerTick = 4;

private:
    bool send(BridgeReply::Kind k, const char* text);
    LoopBridge& m_b;
    Backend& m_backend;
    EventLog* m_log = nullptr;
    bool m_pending = false, m_bg = false, m_have = false;
    BridgeRequest m_req;
    BridgeReply m_out;
    BridgeLogLine m_line;
    BridgeCounters m_count;
};

}  // namespace tcs
}  // namespace fw
