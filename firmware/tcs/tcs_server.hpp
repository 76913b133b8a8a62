// The TCS server (docs/icd.md): client sessions over a polled hal::StreamServer, line assembly into
// fixed buffers, per-client rate limit, the allowlist (others refused at connect, or status only from
// the watch list), the idle timeout and the slot reserved for a command client, local/remote, status
// subscriptions; commands go to a Backend (the controller side), one at a time. No heap.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "firmware/tcs/icd.hpp"
#include "firmware/telemetry.hpp"
#include "hal/tcp_server.hpp"

namespace fw {
namespace tcs {

// IPv4 networks: the allowlist (may command the mount) or the watch list (status only: PING, STATUS,
// SUBSCRIBE, QUIT).
class Allowlist {
public:
    static constexpr std::size_t kCapacity = 8;
    // "A.B.C.D/N,A.B.C.D,..." (no prefix: /32). Replaces the list; false and unchanged on bad text,
    // with the reason in `why` (kMaxReason bytes) when given.
    bool parse(const char* text, char* why = nullptr);
    bool add(std::uint32_t addr, int prefix);  // false when full or prefix outside 0..32
    void clear() { m_n = 0; }
    bool allows(std::uint32_t ipv4) const;
    std::size_t size() const { return m_n; }
private:
    struct Net { std::uint32_t addr, mask; };
    std::array<Net, kCapacity> m_net{};
    std::size_t m_n = 0;
};

// What a status line carries: the telemetry record plus what the ACU's TCS side knows.
struct StatusSnapshot {
    TelemetryRecord rec;
    std::int64_t utc_ns = 0;         // UTC of the record (0: no clock)
    bool on_source = false;          // a track target is set and the actual position is within 1 arcsec of it
    const char* track = "none";      // what tracks: "none", "emulated" (hexsim serve) or "controller"
    unsigned corr_enabled = 0;       // corr:: enable bits in force
    bool optical = false;
    bool remote = true;              // filled in by the server
    const char* safety = "Normal";   // the supervisor's state (safety::stateName)
    const char* cause = "None";      // its first latched cause (safety::causeName)
    const char* hpc = "none";        // the HPC's state (none fitted, silent, waiting, clear, tripped, recovery)
    const char* hpc_cause = "none";  // its first cause (safety::hpcCauseName)
    // Time and logs (docs/time.md): the IERS state of DUT1 and polar motion (fw::eopStateName), log
    // records dropped, clock steps seen, how far the sky time is behind CLOCK_REALTIME (s).
    const char* eop = "none";
    std::uint32_t log_dropped = 0;
    std::uint32_t clock_steps = 0;
    double sky_behind_s = 0;
    // The two CAN buses (fw::canopen::Master::stateName: ok, passive, off, lost, booting, failed; none: no bus).
    const char* can0 = "none";
    const char* can1 = "none";
};
// "<prefix> utc=... mode=... cmd=... act=... len=... faults=...\r\n"; returns the length.
std::size_t formatStatus(char* buf, std::size_t cap, const char* prefix, const StatusSnapshot& s);

enum class [[nodiscard]] Exec : std::uint8_t {
    Done,     // the reply (OK ... or ERR ...) is in the reply buffer
    Pending,  // handed to the controller's queue; the reply comes from completed()
    Background,  // handed to a lower-priority worker (a file to read); the reply comes from backgroundDone()
    Busy,     // cannot take it now (queue full); the server keeps the line and retries next poll
    // Handed to the loop's thread (fw::tcs::LoopBridge): the disposition (Done with the reply, Pending,
    // Background) comes from forwarded() in a later poll; the session's next lines wait for it, so that
    // a Done reply keeps its place among them.
    Forwarded,
};

// The controller side of the ICD. execute() gets only parsed, allowed, rate-checked, state-changing
// requests other than CONTROL (the server owns local/remote).
class Backend {
protected:
    ~Backend() = default;  // not deleted through a Backend*: no deleting destructor, no operator delete
public:
    virtual Exec execute(const Request& r, char* reply, std::size_t cap) = 0;
    // After Pending: true once the controller has taken the command, with the reply filled.
    virtual bool completed(char* reply, std::size_t cap) = 0;
    // After Background: true once the worker has finished, with the reply filled. One at a time: a
    // backend with a job running answers the next one itself (Done, ERR 31).
    virtual bool backgroundDone(char* /*reply*/, std::size_t /*cap*/) { return false; }
    // After Forwarded: Forwarded while undecided, then once Done (reply filled), Pending or Background.
    virtual Exec forwarded(char* /*reply*/, std::size_t /*cap*/) { return Exec::Forwarded; }
    virtual void status(StatusSnapshot& out) = 0;
};

// What the 5 ms loop polls each running tick (fw::Acu): the server itself where it runs in the loop
// (hexsim serve, the lock-step simulation), or the loop's end of the bridge to the server's thread
// (hexacu, hexsim rt-check: fw::tcs::LoopPump).
class LoopPort {
public:
    virtual void poll(std::int64_t now_ns) = 0;
    virtual bool remote() const = 0;  // CONTROL REMOTE (true) or LOCAL

protected:
    ~LoopPort() = default;
};

struct TcsConfig {
    int max_clients = 8;          // sessions at once besides the reserved one (at most kMaxClients)
    int max_status_clients = 2;   // of them, at most this many from the watch list (status only)
    double idle_timeout_s = 60.0; // a session with no input for this long and no subscription is closed
    double rate_per_s = 20.0;     // sustained command lines per second per client
    double burst = 20.0;          // lines a client may send at once before the rate applies
    int lines_per_poll = 8;       // lines handled per client per poll (bounds the work per tick)
};

struct TcsCounters {
    std::uint32_t accepted = 0, refused_clients = 0, lines = 0, errors = 0, rate_limited = 0;
    std::uint32_t dropped_clients = 0, status_lines = 0, status_skipped = 0;
    std::uint32_t idle_closed = 0, outside_refused = 0, reserve_replaced = 0;
};

class TcsServer final : public LoopPort {
public:
    TcsServer(hal::StreamServer& io, Backend& backend, const TcsConfig& cfg = TcsConfig());
    Allowlist& allowlist() { return m_allow; }
    Allowlist& watchlist() { return m_watch; }  // empty unless configured: outside the allowlist is refused
    // Accepts, reads, handles complete lines, streams status, writes. Non-blocking, bounded.
    void poll(std::int64_t now_ns) override;
    bool remote() const override { return m_remote; }
    int clients() const;
    const TcsCounters& counters() const { return m_count; }
    // Called (in poll) with every reply to a command line: the client's address, the line (at most
    // kCommandEcho - 1 bytes of it), the reply; the ACU's event log. nullptr: none.
    using ReplyObserver = void (*)(void* ctx, std::uint32_t peer, const char* command, const char* reply, std::size_t len);
    void setReplyObserver(ReplyObserver f, void* ctx) {
        m_observer = f;
        m_observer_ctx = ctx;
    }
    static constexpr std::size_t kCommandEcho = 96;

    static constexpr std::size_t kInBuf = 1024;  // bytes buffered per client (a few lines)
    static constexpr std::size_t kOutBuf = 4096; // reply backlog per client; a client beyond it is dropped
    // Ordinary sessions at most; one more slot is reserved for a command client, one is the spare a
    // refusal is written on.
    static constexpr int kMaxClients = hal::kMaxStreamSlots - 2;
    // The reserved slot's holder gives way to a new command client once silent this long (ns).
    static constexpr std::int64_t kReserveYieldNs = 1000000000;
    static constexpr double kMaxIdleTimeoutS = 1e6;  // longer timeouts are cut to this

private:
    struct Session {
        bool open = false;
        bool allowed = false;
        bool discarding = false;   // inside a line over kMaxLine bytes: dropped up to its '\n'
        bool quit = false;         // close once the output is flushed
        bool eof = false;          // the peer sent all it will: its complete lines are answered, then closed
        bool reserve = false;      // holds the reserved slot
        std::uint32_t peer = 0;
        std::size_t in_len = 0, out_len = 0;
        double tokens = 0;
        std::int64_t last_ns = 0;
        std::int64_t last_input_ns = 0;  // for the idle timeout
        std::int64_t sub_period_ns = 0, next_status_ns = 0;
        char in[kInBuf];
        char out[kOutBuf];
        char cmd[kCommandEcho];  // the line being answered, for the reply observer ("": answered)
    };
    enum class LineResult : std::uint8_t { Handled, Retry };

    void acceptNew(std::int64_t now_ns);
    void refuse(int slot, ErrCode code, const char* why);
    void closeIdle(std::int64_t now_ns);
    void readInput(int slot);
    void handleLines(int slot, std::int64_t now_ns);
    LineResult handleLine(int slot, const char* line, std::size_t len, std::int64_t now_ns);
    // The stages of handleLine, in order: chargeRateLimit, admitted and underRemoteControl return false,
    // answerInServer true, when they answered the line (it ends there).
    [[nodiscard]] bool chargeRateLimit(int slot, std::int64_t now_ns);
    [[nodiscard]] bool admitted(int slot);
    [[nodiscard]] bool answerInServer(int slot, std::int64_t now_ns);
    [[nodiscard]] bool underRemoteControl(int slot);
    LineResult toBackend(int slot);
    void collectForwarded();
    // A session whose command the controller or the worker holds: not idle, not closed at end of input.
    bool holds(int slot) const { return m_pending_slot == slot || m_bg_slot == slot || m_fwd_slot == slot; }
    // cmd: the command answered (nullptr: the session's line being handled), for the reply observer.
    bool reply(int slot, const char* text, std::size_t len, const char* cmd = nullptr);
    bool replyError(int slot, ErrCode code, const char* reason);
    void streamStatus(std::int64_t now_ns);
    void flush(int slot);
    void drop(int slot);

    hal::StreamServer& m_io;
    Backend& m_backend;
    TcsConfig m_cfg;
    Allowlist m_allow;
    Allowlist m_watch;
    std::array<Session, hal::kMaxStreamSlots> m_s;
    int m_pending_slot = -1;  // the session whose command the controller holds (-1: none)
    bool m_pending = false;
    int m_bg_slot = -1;       // the session whose file the backend's worker reads (-1: none)
    bool m_bg = false;
    int m_fwd_slot = -1;      // the session whose command is forwarded, its disposition not yet back
    bool m_fwd = false;
    std::int64_t m_now_ns = 0;  // of the current poll
    bool m_remote = true;
    TcsCounters m_count;
    Request m_req;
    char m_line[kMaxReply];
    ReplyObserver m_observer = nullptr;
    char m_pending_cmd[kCommandEcho] = {};  // the commands in the controller and the worker
    char m_bg_cmd[kCommandEcho] = {};
    char m_fwd_cmd[kCommandEcho] = {};
    void* m_observer_ctx = nullptr;
};

}  // namespace tcs
}  // namespace fw
