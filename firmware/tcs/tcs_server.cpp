#include "firmware/tcs/tcs_server.hpp"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include "textio/number.hpp"

namespace fw {
namespace tcs {

namespace {
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr int kReadsPerPoll = 2;
}  // namespace

// ---- allowlist -------------------------------------------------------------------------------

bool Allowlist::add(std::uint32_t addr, int prefix) {
    if (m_n >= kCapacity || prefix < 0 || prefix > 32) return false;
    const std::uint32_t mask = prefix == 0 ? 0u : (0xFFFFFFFFu << (32 - prefix));
    m_net[m_n++] = Net{addr & mask, mask};
    return true;
}

bool Allowlist::allows(std::uint32_t ip) const {
    for (std::size_t i = 0; i < m_n; ++i)
        if ((ip & m_net[i].mask) == m_net[i].addr) return true;
    return false;
}

bool Allowlist::parse(const char* text, char* why) {
    Allowlist next;
    const char* p = text ? text : "";
    std::size_t item = 0;
    while (true) {
        const char* end = p;
        while (*end && *end != ',') ++end;
        const std::size_t len = static_cast<std::size_t>(end - p);
        const char* slash = p;
        while (slash < end && *slash != '/') ++slash;
        std::uint32_t addr = 0;
        int prefix = 32;
        bool ok = len > 0 && hal::parseIpv4(p, static_cast<std::size_t>(slash - p), addr);
        if (ok && slash < end) {
            const char* d = slash + 1;
            int v = 0, digits = 0;
            for (; d < end && digits < 3; ++d, ++digits) {
                if (*d < '0' || *d > '9') break;
                v = v * 10 + (*d - '0');
            }
            ok = digits > 0 && d == end && v <= 32;
            prefix = v;
        }
        ++item;
        if (!ok || !next.add(addr, prefix)) {
            if (why)
                textio::format(why, kMaxReason, ok ? "allowlist: more than %zu networks" : "allowlist item %zu '%.*s' is not A.B.C.D[/0..32]",
                              ok ? kCapacity : item, static_cast<int>(len > 40 ? 40 : len), p);
            return false;
        }
        if (!*end) break;
        p = end + 1;
    }
    *this = next;
    return true;
}

// ---- status line -----------------------------------------------------------------------------

std::size_t formatStatus(char* buf, std::size_t cap, const char* prefix, const StatusSnapshot& s) {
    const TelemetryRecord& r = s.rec;
    const double d = kRadToDeg;
    const long long utc_s = static_cast<long long>(s.utc_ns / 1000000000);
    const long utc_us = static_cast<long>((s.utc_ns % 1000000000) / 1000);
    int n = textio::format(
        buf, cap,
        "%s utc=%lld.%06ld t=%.3f tick=%u mode=%s cmd=%.7f,%.7f,%.7f act=%.7f,%.7f,%.7f skypol=%.7f,%.7f "
        "len=%.6f,%.6f,%.6f,%.6f,%.6f,%.6f track_err_arcsec=%.3f ttl_s=%.1f faults=0x%08x control=%s track=%s "
        "onsource=%d corr=0x%02x corrmode=%s",
        prefix, utc_s, utc_us, static_cast<double>(r.time_ns) * 1e-9, static_cast<unsigned>(r.tick), modeName(r.mode),
        r.cmd_az * d, r.cmd_el * d, r.cmd_hexpol * d, r.act_az * d, r.act_el * d, r.act_hexpol * d, r.cmd_skypol * d,
        r.act_skypol * d, r.len_main[0], r.len_main[1], r.len_main[2], r.len_main[3], r.len_main[4], r.len_main[5],
        r.tracking_error * d * 3600.0, r.time_to_limit_s, static_cast<unsigned>(r.faults), s.remote ? "remote" : "local",
        s.track, s.on_source ? 1 : 0, s.corr_enabled & 0xFFu, s.optical ? "optical" : "radio");
    if (n < 0) return 0;
    if (static_cast<std::size_t>(n) >= cap) return cap - 1;
    // Appended fields (docs/icd.md): readers of the fields above see the same line up to here.
    const corr::Values& c = r.corrections;
    const double as = d * 3600.0;
    const int m = textio::format(
        buf + n, cap - static_cast<std::size_t>(n),
        " tgt=%.6f,%.6f,%.6f,%.6f,%.6f,%.6f spd_mm_s=%.3f,%.3f,%.3f,%.3f,%.3f,%.3f ferr_um=%.1f,%.1f,%.1f,%.1f,%.1f,%.1f"
        " corr_arcsec=%.2f,%.2f,%.2f,%.2f,%.2f,%.2f,%.2f dl_um=%.1f,%.1f,%.1f,%.1f,%.1f,%.1f safety=%s cause=%s"
        " hpc=%s hpc_cause=%s eop=%s log_drop=%u clock_steps=%u sky_behind_s=%.3f can=%s,%s\r\n",
        r.len_target[0], r.len_target[1], r.len_target[2], r.len_target[3], r.len_target[4], r.len_target[5],
        r.speed_cmd[0] * 1e3, r.speed_cmd[1] * 1e3, r.speed_cmd[2] * 1e3, r.speed_cmd[3] * 1e3, r.speed_cmd[4] * 1e3,
        r.speed_cmd[5] * 1e3, r.following[0] * 1e6, r.following[1] * 1e6, r.following[2] * 1e6, r.following[3] * 1e6,
        r.following[4] * 1e6, r.following[5] * 1e6, c.del_refraction * as, c.daz_ot * as, c.del_ot * as, c.daz_it * as,
        c.del_it * as, c.daz_model * as, c.del_model * as, c.dl_tot[0] * 1e6, c.dl_tot[1] * 1e6, c.dl_tot[2] * 1e6,
        c.dl_tot[3] * 1e6, c.dl_tot[4] * 1e6, c.dl_tot[5] * 1e6, s.safety, s.cause, s.hpc, s.hpc_cause, s.eop,
        static_cast<unsigned>(s.log_dropped), static_cast<unsigned>(s.clock_steps),
        s.sky_behind_s > 1e7 ? 1e7 : (s.sky_behind_s < -1e7 ? -1e7 : s.sky_behind_s), s.can0, s.can1);
    if (m < 0) return 0;
    n += m;
    return static_cast<std::size_t>(n) < cap ? static_cast<std::size_t>(n) : cap - 1;
}

// ---- server ----------------------------------------------------------------------------------

TcsServer::TcsServer(hal::StreamServer& io, Backend& backend, const TcsConfig& cfg)
    : m_io(io), m_backend(backend), m_cfg(cfg) {
    if (m_cfg.max_clients > kMaxClients) m_cfg.max_clients = kMaxClients;
    if (m_cfg.max_clients < 1) m_cfg.max_clients = 1;
    if (m_cfg.max_status_clients > m_cfg.max_clients) m_cfg.max_status_clients = m_cfg.max_clients;
    if (m_cfg.max_status_clients < 0) m_cfg.max_status_clients = 0;
    if (!(m_cfg.idle_timeout_s >= 0)) m_cfg.idle_timeout_s = 0;                    // NaN or negative: never
    if (m_cfg.idle_timeout_s > kMaxIdleTimeoutS) m_cfg.idle_timeout_s = kMaxIdleTimeoutS;  // keeps the ns in range
    m_allow.add(0x7F000000u, 8);  // 127.0.0.0/8 until configured
}

int TcsServer::clients() const {
    int n = 0;
    for (const Session& s : m_s) n += s.open ? 1 : 0;
    return n;
}

void TcsServer::drop(int slot) {
    m_io.close(slot);
    Session& s = m_s[slot];
    s.open = false;
    s.eof = s.reserve = false;
    s.in_len = s.out_len = 0;  // a partial line dies with the connection: nothing is executed
    if (m_pending_slot == slot) m_pending_slot = -1;  // its reply has nowhere to go
    if (m_bg_slot == slot) m_bg_slot = -1;
    if (m_fwd_slot == slot) m_fwd_slot = -1;
}

bool TcsServer::reply(int slot, const char* text, std::size_t len, const char* cmd) {
    Session& s = m_s[slot];
    if (!s.open) return false;
    if (s.out_len + len > kOutBuf) {  // the client does not read its replies
        ++m_count.dropped_clients;
        drop(slot);
        return false;
    }
    std::memcpy(s.out + s.out_len, text, len);
    s.out_len += len;
    if (m_observer && cmd) {
        if (cmd[0]) m_observer(m_observer_ctx, s.peer, cmd, text, len);
    } else if (m_observer && s.cmd[0]) {
        m_observer(m_observer_ctx, s.peer, s.cmd, text, len);
        s.cmd[0] = '\0';
    }
    return true;
}

bool TcsServer::replyError(int slot, ErrCode code, const char* reason) {
    ++m_count.errors;
    const std::size_t n = formatError(m_line, sizeof m_line, code, reason);
    return reply(slot, m_line, n);
}

void TcsServer::refuse(int slot, ErrCode code, const char* why) {
    char msg[kMaxReply];
    const std::size_t n = formatError(msg, sizeof msg, code, why);
    m_io.write(slot, msg, n);  // best effort: the socket is new, its buffer empty
    m_io.close(slot);
    ++m_count.refused_clients;
}

// Who gets a session: allowlisted peers take one of max_clients ordinary sessions, or the reserved one
// when those are full (its holder gives way to the next command client once silent for
// kReserveYieldNs), so that a STOP can always get in; watch-list peers take at most
// max_status_clients ordinary sessions and never the reserved one; anyone else is refused here,
// before taking a session.
void TcsServer::acceptNew(std::int64_t now_ns) {
    for (int k = 0; k < hal::kMaxStreamSlots; ++k) {
        std::uint32_t peer = 0;
        const int slot = m_io.accept(peer);
        if (slot < 0) return;
        if (slot >= hal::kMaxStreamSlots) { m_io.close(slot); continue; }
        const bool allowed = m_allow.allows(peer);
        char why[kMaxReason];
        if (!allowed && !m_watch.allows(peer)) {
            std::snprintf(why, sizeof why, "client %" PRIu32 ".%" PRIu32 ".%" PRIu32 ".%" PRIu32 " is outside the allowlist: connection refused",
                          (peer >> 24) & 255u, (peer >> 16) & 255u, (peer >> 8) & 255u, peer & 255u);
            refuse(slot, ErrCode::NotAllowed, why);
            ++m_count.outside_refused;
            continue;
        }
        int ordinary = 0, watchers = 0, holder = -1;
        for (int i = 0; i < hal::kMaxStreamSlots; ++i) {
            const Session& o = m_s[i];
            if (!o.open) continue;
            if (o.reserve) holder = i;
            else ++ordinary;
            if (!o.allowed) ++watchers;
        }
        bool reserve = false;
        if (!allowed && watchers >= m_cfg.max_status_clients) {
            std::snprintf(why, sizeof why, "too many status-only clients (at most %d)", m_cfg.max_status_clients);
            refuse(slot, ErrCode::Busy, why);
            continue;
        }
        if (ordinary >= m_cfg.max_clients) {
            const bool yields = holder >= 0 && now_ns - m_s[holder].last_input_ns >= kReserveYieldNs &&
                                !holds(holder) && m_s[holder].in_len == 0;
            if (!allowed || (holder >= 0 && !yields)) {
                std::snprintf(why, sizeof why, "too many clients (at most %d, and the reserved slot is in use)", m_cfg.max_clients);
                refuse(slot, ErrCode::Busy, why);
                continue;
            }
            if (holder >= 0) {
                ++m_count.reserve_replaced;
                flush(holder);  // what it was owed, then closed
                drop(holder);
            }
            reserve = true;
        }
        Session& s = m_s[slot];
        s.open = true;
        s.allowed = allowed;
        s.reserve = reserve;
        s.discarding = s.quit = s.eof = false;
        s.peer = peer;
        s.cmd[0] = '\0';
        s.in_len = s.out_len = 0;
        s.tokens = m_cfg.burst;
        s.last_ns = s.last_input_ns = now_ns;
        s.sub_period_ns = 0;
        s.next_status_ns = now_ns;
        ++m_count.accepted;
    }
}

// Closes sessions that sent nothing for idle_timeout_s and have no subscription, no command in the
// controller and no file being read for them: an idle connection cannot hold a slot for ever.
void TcsServer::closeIdle(std::int64_t now_ns) {
    const std::int64_t limit = static_cast<std::int64_t>(m_cfg.idle_timeout_s * 1e9);
    if (limit <= 0) return;
    for (int i = 0; i < hal::kMaxStreamSlots; ++i) {
        Session& s = m_s[i];
        if (!s.open || s.sub_period_ns > 0 || holds(i)) continue;
        if (now_ns - s.last_input_ns < limit) continue;
        ++m_count.idle_closed;
        flush(i);
        drop(i);
    }
}

void TcsServer::readInput(int slot) {
    Session& s = m_s[slot];
    for (int k = 0; k < kReadsPerPoll && s.open && !s.quit && !s.eof; ++k) {
        if (s.in_len >= kInBuf) return;  // full: lines are waiting to be handled
        const long n = m_io.read(slot, s.in + s.in_len, kInBuf - s.in_len);
        if (n < 0) { s.eof = true; return; }  // its complete lines are still answered (flush closes it)
        if (n == 0) return;
        s.last_input_ns = m_now_ns;
        // A line over the limit is refused as soon as it is known to be too long, then skipped.
        std::size_t start = s.in_len;
        s.in_len += static_cast<std::size_t>(n);
        if (s.discarding) {
            std::size_t i = start;
            while (i < s.in_len && s.in[i] != '\n') ++i;
            if (i == s.in_len) { s.in_len = start; continue; }
            std::memmove(s.in + start, s.in + i + 1, s.in_len - i - 1);
            s.in_len = start + (s.in_len - i - 1);
            s.discarding = false;
        }
    }
}

void TcsServer::handleLines(int slot, std::int64_t now_ns) {
    Session& s = m_s[slot];
    for (int k = 0; k < m_cfg.lines_per_poll && s.open && !s.quit; ++k) {
        if (m_fwd && m_fwd_slot == slot) return;  // its lines wait for the forwarded one's disposition
        std::size_t nl = 0;
        while (nl < s.in_len && s.in[nl] != '\n') ++nl;
        if (nl == s.in_len) {  // no complete line
            if (s.eof) { s.in_len = 0; return; }  // a partial line at the end of input changes nothing
            if (s.in_len > kMaxLine + 1) {  // +1: a '\r' before the '\n'
                ++m_count.lines;
                replyError(slot, ErrCode::TooLong, "line is longer than 256 bytes");
                s.in_len = 0;
                s.discarding = true;
            }
            return;
        }
        if (handleLine(slot, s.in, nl, now_ns) == LineResult::Retry) return;
        if (!s.open) return;
        std::memmove(s.in, s.in + nl + 1, s.in_len - nl - 1);
        s.in_len -= nl + 1;
    }
}

// One request line: parse, charge the rate limit, answer what the server answers itself, check
// the allowlist and local control, then hand the request to the controller.
TcsServer::LineResult TcsServer::handleLine(int slot, const char* line, std::size_t len, std::int64_t now_ns) {
    Session& s = m_s[slot];
    std::size_t b = 0;
    while (b < len && (line[b] == ' ' || line[b] == '\t' || line[b] == '\r')) ++b;
    if (b == len) return LineResult::Handled;  // blank lines are ignored (no reply)
    if (m_observer) {
        std::size_t e = len;
        while (e > b && (line[e - 1] == '\r' || line[e - 1] == ' ')) --e;
        const std::size_t n = e - b < kCommandEcho - 1 ? e - b : kCommandEcho - 1;
        std::memcpy(s.cmd, line + b, n);
        s.cmd[n] = '\0';
    }

    ParseError err;
    const bool parsed = parseLine(line, len, m_req, err);
    const bool needs_backend = parsed && opChangesState(m_req.op) && m_req.op != Op::Control &&
                               s.allowed && (m_remote || m_req.op == Op::Stop);
    if (needs_backend && (m_pending || m_fwd)) return LineResult::Retry;  // one command in the controller at a time
    if (!chargeRateLimit(slot, now_ns)) return LineResult::Handled;
    if (!parsed) {
        replyError(slot, err.code, err.reason);
        return LineResult::Handled;
    }
    if (!admitted(slot)) return LineResult::Handled;
    if (answerInServer(slot, now_ns)) return LineResult::Handled;
    if (!underRemoteControl(slot)) return LineResult::Handled;
    return toBackend(slot);
}

// Rate limit (token bucket on the poll clock), charged once per line; false: the line is dropped
// (and answered).
bool TcsServer::chargeRateLimit(int slot, std::int64_t now_ns) {
    Session& s = m_s[slot];
    const double dt = static_cast<double>(now_ns - s.last_ns) * 1e-9;
    s.last_ns = now_ns;
    if (dt > 0) s.tokens = std::fmin(m_cfg.burst, s.tokens + dt * m_cfg.rate_per_s);
    ++m_count.lines;
    if (s.tokens < 1.0) {
        ++m_count.rate_limited;
        char why[96];
        textio::format(why, sizeof why, "rate limit: at most %.0f commands per second (burst %.0f); line dropped",
                      m_cfg.rate_per_s, m_cfg.burst);
        replyError(slot, ErrCode::RateLimited, why);
        return false;
    }
    s.tokens -= 1.0;
    return true;
}

// A client outside the allowlist may only read; false: refused (and answered).
bool TcsServer::admitted(int slot) {
    const Session& s = m_s[slot];
    if (!opChangesState(m_req.op) || s.allowed) return true;
    char why[kMaxReason];
    std::snprintf(why, sizeof why, "%s: client %" PRIu32 ".%" PRIu32 ".%" PRIu32 ".%" PRIu32 " is outside the allowlist (status only)", opName(m_req.op),
                  (s.peer >> 24) & 255u, (s.peer >> 16) & 255u, (s.peer >> 8) & 255u, s.peer & 255u);
    replyError(slot, ErrCode::NotAllowed, why);
    return false;
}

// The requests the server answers itself (PING, STATUS, SUBSCRIBE, QUIT, CONTROL); true: answered.
bool TcsServer::answerInServer(int slot, std::int64_t now_ns) {
    Session& s = m_s[slot];
    char text[kMaxReply];
    switch (m_req.op) {
        case Op::Ping: {
            const int n = std::snprintf(text, sizeof text, "OK PONG access=%s control=%s\r\n",
                                        s.allowed ? "command" : "status", m_remote ? "remote" : "local");
            reply(slot, text, static_cast<std::size_t>(n));
            return true;
        }
        case Op::Status: {
            StatusSnapshot snap;
            m_backend.status(snap);
            snap.remote = m_remote;
            reply(slot, text, formatStatus(text, sizeof text, "OK STATUS", snap));
            return true;
        }
        case Op::Subscribe: {
            s.sub_period_ns = m_req.rate_hz > 0 ? static_cast<std::int64_t>(1e9 / m_req.rate_hz + 0.5) : 0;
            s.next_status_ns = now_ns;
            const int n = textio::format(text, sizeof text, "OK SUBSCRIBE %g\r\n", m_req.rate_hz);
            reply(slot, text, static_cast<std::size_t>(n));
            return true;
        }
        case Op::Quit:
            reply(slot, "OK BYE\r\n", 8);
            s.quit = true;
            return true;
        case Op::Control: {
            m_remote = m_req.on;
            const int n = std::snprintf(text, sizeof text, "OK CONTROL %s\r\n", m_remote ? "REMOTE" : "LOCAL");
            reply(slot, text, static_cast<std::size_t>(n));
            return true;
        }
        default: return false;
    }
}

// Under local control only STOP and queries (INFO) pass; false: refused (and answered).
bool TcsServer::underRemoteControl(int slot) {
    if (m_remote || m_req.op == Op::Stop || !opChangesState(m_req.op)) return true;
    char why[kMaxReason];
    std::snprintf(why, sizeof why, "%s: the ACU is under local control (CONTROL REMOTE hands it back; STOP always works)",
                  opName(m_req.op));
    replyError(slot, ErrCode::Local, why);
    return false;
}

// The controller executes the request: answered now, later (pending, background), or busy (retried,
// the rate-limit token refunded).
TcsServer::LineResult TcsServer::toBackend(int slot) {
    Session& s = m_s[slot];
    char text[kMaxReply];
    text[0] = '\0';
    const Exec e = m_backend.execute(m_req, text, sizeof text);
    if (e == Exec::Busy) {
        s.tokens += 1.0;  // not charged: the line is retried
        --m_count.lines;
        return LineResult::Retry;
    }
    if (e == Exec::Pending) {
        m_pending = true;
        m_pending_slot = slot;
        std::memcpy(m_pending_cmd, s.cmd, sizeof m_pending_cmd);
        s.cmd[0] = '\0';
        return LineResult::Handled;
    }
    if (e == Exec::Background) {
        m_bg = true;
        m_bg_slot = slot;
        std::memcpy(m_bg_cmd, s.cmd, sizeof m_bg_cmd);
        s.cmd[0] = '\0';
        return LineResult::Handled;
    }
    if (e == Exec::Forwarded) {
        m_fwd = true;
        m_fwd_slot = slot;
        std::memcpy(m_fwd_cmd, s.cmd, sizeof m_fwd_cmd);
        s.cmd[0] = '\0';
        return LineResult::Handled;
    }
    reply(slot, text, std::strlen(text));
    return LineResult::Handled;
}

void TcsServer::streamStatus(std::int64_t now_ns) {
    bool have = false;
    StatusSnapshot snap;
    std::size_t n = 0;
    for (int i = 0; i < hal::kMaxStreamSlots; ++i) {
        Session& s = m_s[i];
        if (!s.open || s.sub_period_ns <= 0 || now_ns < s.next_status_ns) continue;
        if (!have) {
            m_backend.status(snap);
            snap.remote = m_remote;
            n = formatStatus(m_line, sizeof m_line, "TLM", snap);
            have = true;
        }
        s.next_status_ns += s.sub_period_ns;
        if (s.next_status_ns <= now_ns) s.next_status_ns = now_ns + s.sub_period_ns;  // fell behind: no burst
        if (s.out_len + n > kOutBuf) { ++m_count.status_skipped; continue; }  // a slow reader loses records, not replies
        std::memcpy(s.out + s.out_len, m_line, n);
        s.out_len += n;
        ++m_count.status_lines;
    }
}

void TcsServer::flush(int slot) {
    Session& s = m_s[slot];
    if (!s.open) return;
    if (s.out_len > 0) {
        const long n = m_io.write(slot, s.out, s.out_len);
        if (n < 0) { drop(slot); return; }
        const std::size_t w = static_cast<std::size_t>(n);
        std::memmove(s.out, s.out + w, s.out_len - w);
        s.out_len -= w;
    }
    if (s.quit && s.out_len == 0) drop(slot);
    else if (s.eof && s.in_len == 0 && s.out_len == 0 && !holds(slot)) drop(slot);
}

// The disposition of the forwarded command: its reply now (Done), or later as Pending / Background.
void TcsServer::collectForwarded() {
    char text[kMaxReply];
    text[0] = '\0';
    const Exec e = m_backend.forwarded(text, sizeof text);
    if (e == Exec::Forwarded || e == Exec::Busy) return;  // not decided yet (Busy: the loop retries it)
    m_fwd = false;
    const int slot = m_fwd_slot;
    m_fwd_slot = -1;
    if (e == Exec::Pending) {
        m_pending = true;
        m_pending_slot = slot;
        std::memcpy(m_pending_cmd, m_fwd_cmd, sizeof m_pending_cmd);
    } else if (e == Exec::Background) {
        m_bg = true;
        m_bg_slot = slot;
        std::memcpy(m_bg_cmd, m_fwd_cmd, sizeof m_bg_cmd);
    } else if (slot >= 0) {
        reply(slot, text, std::strlen(text), m_fwd_cmd);
    }
}

void TcsServer::poll(std::int64_t now_ns) {
    if (m_fwd) collectForwarded();
    if (m_pending) {
        char text[kMaxReply];
        text[0] = '\0';
        if (m_backend.completed(text, sizeof text)) {
            m_pending = false;
            if (m_pending_slot >= 0) reply(m_pending_slot, text, std::strlen(text), m_pending_cmd);
            m_pending_slot = -1;
        }
    }
    if (m_bg) {
        char text[kMaxReply];
        text[0] = '\0';
        if (m_backend.backgroundDone(text, sizeof text)) {
            m_bg = false;
            if (m_bg_slot >= 0) reply(m_bg_slot, text, std::strlen(text), m_bg_cmd);
            m_bg_slot = -1;
        }
    }
    m_now_ns = now_ns;
    closeIdle(now_ns);
    acceptNew(now_ns);
    for (int i = 0; i < hal::kMaxStreamSlots; ++i) {
        if (!m_s[i].open) continue;
        readInput(i);
        if (m_s[i].open) handleLines(i, now_ns);
    }
    streamStatus(now_ns);
    for (int i = 0; i < hal::kMaxStreamSlots; ++i) flush(i);
}

}  // namespace tcs
}  // namespace fw
