#include "firmware/tcs/loop_bridge.hpp"

#include <cstdio>
#include <cstring>

namespace fw {
namespace tcs {

namespace {
void copyText(char* dst, std::size_t cap, const char* src) {
    std::size_t n = std::strlen(src);
    if (n >= cap) n = cap - 1;
    std::memcpy(dst, src, n);
    dst[n] = '\0';
}
}  // namespace

// ---- thread side -------------------------------------------------------------------------------

Exec BridgeBackend::execute(const Request& r, char* /*reply*/, std::size_t /*cap*/) {
    BridgeRequest q;
    q.req = r;
    q.forwarded_ns = m_now_ns;
    return m_b.requests.push(q) ? Exec::Forwarded : Exec::Busy;
}

void BridgeBackend::collect() {
    BridgeReply* slot = nullptr;
    for (const BridgeReply* f = m_b.replies.front(); f; f = m_b.replies.front()) {
        bool* have = nullptr;
        switch (f->kind) {
            case BridgeReply::Kind::Done:
            case BridgeReply::Kind::Pending:
            case BridgeReply::Kind::Background: slot = &m_disp; have = &m_have_disp; break;
            case BridgeReply::Kind::Completed: slot = &m_done; have = &m_have_done; break;
            case BridgeReply::Kind::BackgroundDone: slot = &m_bg; have = &m_have_bg; break;
        }
        if (*have) return;  // the server has not taken the previous one of this kind yet: it stays in the ring
        *slot = *f;
        *have = true;
        m_b.replies.drop();
    }
}

Exec BridgeBackend::forwarded(char* reply, std::size_t cap) {
    collect();
    if (!m_have_disp) return Exec::Forwarded;
    m_have_disp = false;
    switch (m_disp.kind) {
        case BridgeReply::Kind::Pending: return Exec::Pending;
        case BridgeReply::Kind::Background: return Exec::Background;
        default: copyText(reply, cap, m_disp.text); return Exec::Done;
    }
}

bool BridgeBackend::completed(char* reply, std::size_t cap) {
    collect();
    if (!m_have_done) return false;
    m_have_done = false;
    copyText(reply, cap, m_done.text);
    return true;
}

bool BridgeBackend::backgroundDone(char* reply, std::size_t cap) {
    collect();
    if (!m_have_bg) return false;
    m_have_bg = false;
    copyText(reply, cap, m_bg.text);
    return true;
}

void BridgeBackend::status(StatusSnapshot& out) { out = m_b.status.read(); }

bool BridgeBackend::postReply(std::uint32_t peer, const char* command, const char* reply, std::size_t len) {
    BridgeLogLine l;
    l.peer = peer;
    copyText(l.command, sizeof l.command, command);
    if (len >= sizeof l.reply) len = sizeof l.reply - 1;
    std::memcpy(l.reply, reply, len);
    l.reply[len] = '\0';
    if (m_b.log_lines.push(l)) return true;
    m_b.log_dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
}

// ---- loop side ---------------------------------------------------------------------------------

bool LoopPump::send(BridgeReply::Kind k, const char* text) {
    m_out.kind = k;
    copyText(m_out.text, sizeof m_out.text, text ? text : "");
    return m_b.replies.push(m_out);
}

// Each step only when the reply ring has room for what it sends, so nothing is taken from the
// backend that could not be passed on (the ring holds 8; at most 3 are ever outstanding).
void LoopPump::poll(std::int64_t now_ns) {
    if (!m_b.serving.load(std::memory_order_relaxed)) m_b.serving.store(true, std::memory_order_release);
    m_backend.status(m_b.status.back());  // first: a reply below is never newer than the status
    m_b.status.publish();
    char text[kMaxReply];
    if (m_pending && m_b.replies.space() >= 1) {
        text[0] = '\0';
        if (m_backend.completed(text, sizeof text)) {
            m_pending = false;
            (void)send(BridgeReply::Kind::Completed, text);
        }
    }
    if (m_bg && m_b.replies.space() >= 1) {
        text[0] = '\0';
        if (m_backend.backgroundDone(text, sizeof text)) {
            m_bg = false;
            (void)send(BridgeReply::Kind::BackgroundDone, text);
        }
    }
    if (!m_have) m_have = m_b.requests.pop(m_req);
    if (m_have && m_b.replies.space() >= 2) {  // (with one pending, the server forwards queries only)
        text[0] = '\0';
        const Exec e = m_backend.execute(m_req.req, text, sizeof text);
        if (e == Exec::Busy) {
            ++m_count.busy_retries;  // kept; executed again next tick, as the server would retry it
        } else {
            m_have = false;
            ++m_count.requests;
            const std::int64_t age = now_ns - m_req.forwarded_ns;
            if (age > m_count.max_request_age_ns) m_count.max_request_age_ns = age;
            m_count.sum_request_age_ns += age;
            if (e == Exec::Pending) {
                m_pending = true;
                (void)send(BridgeReply::Kind::Pending, nullptr);
            } else if (e == Exec::Background) {
                m_bg = true;
                (void)send(BridgeReply::Kind::Background, nullptr);
            } else {
                (void)send(BridgeReply::Kind::Done, text);
            }
        }
    }
    for (int k = 0; k < kLogLinesPerTick && m_b.log_lines.pop(m_line); ++k) {
        if (!m_log) continue;
        const unsigned p = static_cast<unsigned>(m_line.peer);  // uint32_t is unsigned long on some targets
        std::size_t len = std::strlen(m_line.reply);
        while (len > 0 && (m_line.reply[len - 1] == '\n' || m_line.reply[len - 1] == '\r')) --len;
        m_log->postDurable(EventLog::Stream::File, "tcs %u.%u.%u.%u '%s' -> %.*s", (p >> 24) & 255u, (p >> 16) & 255u,
                           (p >> 8) & 255u, p & 255u, m_line.command, static_cast<int>(len > 120 ? 120 : len), m_line.reply);
    }
    m_count.log_dropped = m_b.log_dropped.load(std::memory_order_relaxed);
}

}  // namespace tcs
}  // namespace fw
