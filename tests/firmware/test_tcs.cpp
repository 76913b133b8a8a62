// TCS interface: the ICD parser (every command, every error), the server (allowlist, rate limit,
// long lines, disconnect mid-line, one reply per command) and the latency to the setpoints.
#include <deque>
#include <string>
#include <vector>
#include "firmware/tcs/controller_backend.hpp"
#include "firmware/tcs/icd.hpp"
#include "firmware/tcs/tcs_server.hpp"
#include "host-sim/sim/sim_board.hpp"
#include "tests/support/alloc_counter.hpp"
#include "CppUTest/TestHarness.h"

using namespace fw::tcs;

namespace {
constexpr double kD = 3.14159265358979323846 / 180.0;

bool parse(const std::string& s, Request& r, ParseError& e) { return parseLine(s.data(), s.size(), r, e); }
ErrCode errOf(const std::string& s) {
    Request r;
    ParseError e;
    return parse(s, r, e) ? ErrCode::None : e.code;
}

// A scripted StreamServer: connections with queued input, collected output.
class FakeServer final : public hal::StreamServer {
public:
    struct Conn { bool open = false; std::uint32_t peer = 0; std::string in, out; bool closed_by_peer = false; };
    std::vector<int> pending;
    Conn c[hal::kMaxStreamSlots];
    int connect(std::uint32_t peer) {
        for (int i = 0; i < hal::kMaxStreamSlots; ++i)
            if (!c[i].open) { c[i] = Conn(); c[i].open = true; c[i].peer = peer; pending.push_back(i); return i; }
        return -1;
    }
    int accept(std::uint32_t& peer) override {
        if (pending.empty()) return -1;
        int s = pending.front();
        pending.erase(pending.begin());
        peer = c[s].peer;
        return s;
    }
    long read(int s, char* buf, std::size_t n) override {
        if (!c[s].open) return -1;
        if (c[s].in.empty()) return c[s].closed_by_peer ? -1 : 0;
        std::size_t k = std::min(n, c[s].in.size());
        std::memcpy(buf, c[s].in.data(), k);
        c[s].in.erase(0, k);
        return static_cast<long>(k);
    }
    long write(int s, const char* buf, std::size_t n) override {
        if (!c[s].open) return -1;
        c[s].out.append(buf, n);
        return static_cast<long>(n);
    }
    void close(int s) override { c[s].open = false; }
    // Complete lines written so far, taken.
    std::vector<std::string> lines(int s) {
        std::vector<std::string> v;
        std::size_t p;
        while ((p = c[s].out.find("\r\n")) != std::string::npos) { v.push_back(c[s].out.substr(0, p)); c[s].out.erase(0, p + 2); }
        return v;
    }
};

// A backend that records what reaches it.
class RecordingBackend final : public Backend {
public:
    std::vector<Op> ops;
    Exec execute(const Request& r, char* reply, std::size_t cap) override {
        ops.push_back(r.op);
        std::snprintf(reply, cap, "OK %s\r\n", opName(r.op));
        return Exec::Done;
    }
    bool completed(char*, std::size_t) override { return false; }
    void status(StatusSnapshot& s) override { s.rec.tick = 42; }
};
constexpr std::uint32_t kLocal = 0x7F000001u;     // 127.0.0.1
constexpr std::uint32_t kOutside = 0x0A000005u;   // 10.0.0.5
}  // namespace

TEST_GROUP(TcsParser) {};

TEST(TcsParser, EveryCommandParses) {
    struct Case { const char* line; Op op; };
    const Case cases[] = {
        {"PING", Op::Ping}, {"status", Op::Status}, {"SUBSCRIBE 10", Op::Subscribe}, {"QUIT", Op::Quit},
        {"PRESET 120 45", Op::Preset}, {"PRESET 120 45 -12.5", Op::Preset},
        {"TRACK RADEC 5.575538889 22.0145", Op::Track}, {"TRACK RADEC 17.96 4.69 PM -802.8 10362.5 SKYPOL 10", Op::Track},
        {"TRACK HADEC -1.5 20 HEXPOL 5", Op::Track}, {"TRACK AZEL 10 60", Op::Track},
        {"PROTRACK CLEAR", Op::ProtrackClear}, {"PROTRACK LOAD 1797000000.5 10 60 0", Op::ProtrackLoad},
        {"PROTRACK APPEND 1797000001 10.1 60.1 0", Op::ProtrackAppend}, {"PROTRACK START", Op::ProtrackStart},
        {"PROTRACK START 1797000000", Op::ProtrackStart}, {"OFFSET 30 -15", Op::Offset}, {"OFFSET 30 -15 0.5", Op::Offset},
        {"STOW", Op::Stow}, {"NEUTRAL", Op::Neutral}, {"STOP", Op::Stop}, {"CORR REFRACTION OFF", Op::CorrSwitch},
        {"CORR MODE OPTICAL", Op::CorrMode}, {"CORR LOAD /etc/hexapod/it-2026.corr", Op::CorrLoad}, {"DUT1 0.087", Op::Dut1},
        {"SITE 19.536 -155.576 3396", Op::Site}, {"RESET", Op::Reset}, {"CONTROL LOCAL", Op::Control},
        {"SIM FAULT 3 0x2310", Op::SimFault},
    };
    for (const Case& c : cases) {
        Request r;
        ParseError e;
        CHECK_TEXT(parse(c.line, r, e), c.line);
        CHECK_TEXT(r.op == c.op, c.line);
    }
}

TEST(TcsParser, ValuesAndUnits) {
    Request r;
    ParseError e;
    CHECK(parse("preset 120 45 -12.5\r", r, e));
    DOUBLES_EQUAL(120 * kD, r.az, 1e-15);
    DOUBLES_EQUAL(45 * kD, r.el, 1e-15);
    DOUBLES_EQUAL(-12.5 * kD, r.hexpol, 1e-15);
    CHECK(parse("TRACK RADEC 6 -30 PM 100 -50 SKYPOL 45", r, e));
    CHECK(r.frame == TrackFrame::RaDec && r.pol == PolMode::Skypol);
    DOUBLES_EQUAL(90 * kD, r.ra, 1e-15);
    DOUBLES_EQUAL(-30 * kD, r.dec, 1e-15);
    DOUBLES_EQUAL(100, r.pmra_masyr, 0);
    DOUBLES_EQUAL(45 * kD, r.pol_value, 1e-15);
    CHECK(parse("OFFSET 3600 -36", r, e));
    DOUBLES_EQUAL(1.0 * kD, r.daz, 1e-15);
    DOUBLES_EQUAL(-0.01 * kD, r.del, 1e-15);
    CHECK(parse("CORR IT OFF", r, e));
    CHECK(!r.on && r.corr_bits == corr::kIt);
    CHECK(parse("SIM FAULT 6 8976", r, e));
    LONGS_EQUAL(6, r.jack);
    LONGS_EQUAL(8976, r.fault_code);
    STRCMP_EQUAL("/etc/hexapod/it-2026.corr", (parse("CORR LOAD /etc/hexapod/it-2026.corr", r, e), r.path));
}

TEST(TcsParser, EveryErrorIsNamedAndChangesNothing) {
    struct Case { const char* line; ErrCode code; const char* mentions; };
    const Case cases[] = {
        {"FLY 1 2", ErrCode::Unknown, "FLY"}, {"TRACK GALACTIC 1 2", ErrCode::Unknown, "GALACTIC"},
        {"PROTRACK REWIND", ErrCode::Unknown, "REWIND"}, {"CORR WIND ON", ErrCode::Unknown, "WIND"},
        {"SIM EXPLODE", ErrCode::Unknown, "SIM"}, {"", ErrCode::Syntax, "empty"}, {"PING now", ErrCode::Syntax, "PING"},
        {"PRESET 120", ErrCode::Syntax, "PRESET"}, {"PRESET 1 40 2 3", ErrCode::Syntax, "PRESET"},
        {"TRACK RADEC 5", ErrCode::Syntax, "TRACK"}, {"TRACK RADEC 5 20 PM 1", ErrCode::Syntax, "PM"},
        {"TRACK AZEL 10 60 HEXPOL 1 SKYPOL 2", ErrCode::Syntax, "SKYPOL"}, {"TRACK AZEL 10 60 HEXPOL", ErrCode::Syntax, "HEXPOL"},
        {"CORR IT MAYBE", ErrCode::Syntax, "MAYBE"}, {"CORR MODE XRAY", ErrCode::Syntax, "XRAY"},
        {"CONTROL SOMEONE", ErrCode::Syntax, "SOMEONE"}, {"SUBSCRIBE", ErrCode::Syntax, "SUBSCRIBE"},
        {"a b c d e f g h i j k l m", ErrCode::Syntax, "too many"},
        {"PRESET abc 40", ErrCode::NotANumber, "abc"}, {"PRESET nan 40", ErrCode::NotANumber, "nan"},
        {"PRESET inf 40", ErrCode::NotANumber, "inf"}, {"PRESET 0x10 40", ErrCode::NotANumber, "0x10"},
        {"PRESET 10 40deg", ErrCode::NotANumber, "40deg"}, {"PRESET 1e999 40", ErrCode::NotANumber, "1e999"},
        {"PRESET . 40", ErrCode::NotANumber, "."}, {"PRESET 1e 40", ErrCode::NotANumber, "1e"},
        {"PRESET .5 40", ErrCode::NotANumber, ".5"}, {"PRESET 120. 40", ErrCode::NotANumber, "120."},
        {"PRESET 120 -.5e1", ErrCode::NotANumber, "-.5e1"}, {"PRESET 1.e2 40", ErrCode::NotANumber, "1.e2"},
        {"PRESET 100000000000000000000000000000000001 40", ErrCode::NotANumber, "PRESET"},
        {"SIM FAULT 3 12x", ErrCode::NotANumber, "12x"},
        {"PRESET 10 29.9", ErrCode::OutOfRange, "el"}, {"PRESET 10 90.1", ErrCode::OutOfRange, "el"},
        {"PRESET 400 40", ErrCode::OutOfRange, "az"}, {"PRESET 10 40 30.5", ErrCode::OutOfRange, "hexpol"},
        {"TRACK RADEC 24 10", ErrCode::OutOfRange, "ra"}, {"TRACK RADEC 1 -91", ErrCode::OutOfRange, "dec"},
        {"TRACK RADEC 1 10 PM 30000 0", ErrCode::OutOfRange, "pmra"}, {"TRACK HADEC 13 10", ErrCode::OutOfRange, "ha"},
        {"TRACK AZEL 1 60 SKYPOL 200", ErrCode::OutOfRange, "skypol"}, {"OFFSET 8000 0", ErrCode::OutOfRange, "daz"},
        {"SUBSCRIBE 11", ErrCode::OutOfRange, "rate"}, {"SUBSCRIBE -1", ErrCode::OutOfRange, "rate"},
        {"DUT1 1.2", ErrCode::OutOfRange, "dut1"}, {"SITE 95 0 0", ErrCode::OutOfRange, "lat"},
        {"SITE 10 200 0", ErrCode::OutOfRange, "lon"}, {"SITE 10 20 10000", ErrCode::OutOfRange, "height"},
        {"PROTRACK LOAD -5 10 60 0", ErrCode::OutOfRange, "utc"}, {"SIM FAULT 7 1", ErrCode::OutOfRange, "jack"},
        {"SIM FAULT 1 0", ErrCode::OutOfRange, "code"}, {"PRESET 10\x01 40", ErrCode::BadChar, "0x01"},
        {"PRESET 10 40 \xc3\xa9", ErrCode::BadChar, "0xc3"},
    };
    for (const Case& c : cases) {
        Request r;
        r.az = 1.25;  // a marker: a failed parse must leave the request untouched
        ParseError e;
        CHECK_TEXT(!parse(c.line, r, e), c.line);
        LONGS_EQUAL_TEXT(static_cast<int>(c.code), static_cast<int>(e.code), c.line);
        CHECK_TEXT(std::strstr(e.reason, c.mentions) != nullptr, e.reason);
        DOUBLES_EQUAL(1.25, r.az, 0);
    }
    std::string long_line = "PRESET 10 40 " + std::string(300, '0');
    LONGS_EQUAL(static_cast<int>(ErrCode::TooLong), static_cast<int>(errOf(long_line)));
    std::string path(201, 'p');
    LONGS_EQUAL(static_cast<int>(ErrCode::OutOfRange), static_cast<int>(errOf("CORR LOAD " + path)));
}

TEST(TcsParser, NoHeap) {
    Request r;
    ParseError e;
    const char* lines[] = {"TRACK RADEC 17.96 4.69 PM -802.8 10362.5 SKYPOL 10", "PRESET nan 40", "FLY", "SITE 19.5 -155.5 3396"};
    testsupport::AllocationScope scope;
    for (int k = 0; k < 100; ++k)
        for (const char* l : lines) parseLine(l, std::strlen(l), r, e);
    LONGS_EQUAL(0, scope.count());
}

TEST_GROUP(TcsServer) {
    FakeServer io;
    RecordingBackend be;
};

TEST(TcsServer, AllowlistParsesAndMatches) {
    Allowlist a;
    char why[kMaxReason] = {};
    CHECK(a.parse("127.0.0.0/8,192.168.1.0/24,10.1.2.3", why));
    CHECK(a.allows(0x7F000001u));
    CHECK(a.allows(0xC0A801FEu));
    CHECK(!a.allows(0xC0A802FEu));
    CHECK(a.allows(0x0A010203u));
    CHECK(!a.allows(0x0A010204u));
    CHECK(!a.parse("127.0.0.0/33", why));
    CHECK(std::strstr(why, "127.0.0.0/33") != nullptr);
    CHECK(!a.parse("300.0.0.1", why));
    CHECK(!a.parse("1.2.3.4,,", why));
    CHECK(a.allows(0x0A010203u));  // unchanged after a bad list
}

TEST(TcsServer, OutsideTheAllowlistIsRefusedBeforeTakingASlot) {
    TcsServer tcs(io, be);
    int s = io.connect(kOutside);
    io.c[s].in = "STOP\n";
    tcs.poll(0);
    auto l = io.lines(s);
    LONGS_EQUAL(1, l.size());
    STRCMP_EQUAL("ERR 20 client 10.0.0.5 is outside the allowlist: connection refused", l[0].c_str());
    CHECK_FALSE(io.c[s].open);
    LONGS_EQUAL(0, tcs.clients());
    LONGS_EQUAL(0, be.ops.size());
    // However many of them: every command client still gets in.
    for (int k = 0; k < 20; ++k) { io.connect(kOutside); tcs.poll(1000000 + k); }
    int c[8];
    for (int& x : c) x = io.connect(kLocal);
    tcs.poll(2000000);
    LONGS_EQUAL(8, tcs.clients());
    for (int x : c) CHECK(io.c[x].open);
}

TEST(TcsServer, WatchListReadsStatusButCannotMove) {
    TcsServer tcs(io, be);
    CHECK(tcs.watchlist().parse("10.0.0.0/8"));
    int s = io.connect(kOutside);
    io.c[s].in = "PRESET 10 40\nSTOW\nSTOP\nPING\nSTATUS\nSUBSCRIBE 0\n";
    tcs.poll(0);
    auto l = io.lines(s);
    LONGS_EQUAL(6, l.size());
    STRNCMP_EQUAL("ERR 20 PRESET: client 10.0.0.5 is outside the allowlist", l[0].c_str(), 55);
    STRNCMP_EQUAL("ERR 20 STOW", l[1].c_str(), 11);
    STRNCMP_EQUAL("ERR 20 STOP", l[2].c_str(), 11);
    STRCMP_EQUAL("OK PONG access=status control=remote", l[3].c_str());
    STRNCMP_EQUAL("OK STATUS utc=", l[4].c_str(), 14);
    CHECK(l[4].find("tick=42") != std::string::npos);
    STRCMP_EQUAL("OK SUBSCRIBE 0", l[5].c_str());
    LONGS_EQUAL(0, be.ops.size());  // nothing reached the controller
    int t = io.connect(kLocal);
    io.c[t].in = "STOW\n";
    tcs.poll(1000000);
    LONGS_EQUAL(1, be.ops.size());
}

TEST(TcsServer, FloodIsRateLimitedPerClient) {
    TcsConfig cfg;
    cfg.lines_per_poll = 100;
    TcsServer tcs(io, be, cfg);
    int s = io.connect(kLocal), quiet = io.connect(kLocal);
    for (int k = 0; k < 50; ++k) io.c[s].in += "STOP\n";
    tcs.poll(0);
    auto l = io.lines(s);
    LONGS_EQUAL(50, l.size());  // one reply per command
    int ok = 0, limited = 0;
    for (auto& x : l) { ok += x.rfind("OK", 0) == 0; limited += x.rfind("ERR 30 rate limit", 0) == 0; }
    LONGS_EQUAL(20, ok);         // the burst
    LONGS_EQUAL(30, limited);
    LONGS_EQUAL(20, be.ops.size());
    io.c[quiet].in = "STOP\n";  // another client is not affected
    io.c[s].in = "STOP\n";
    tcs.poll(100000000);  // 0.1 s later: 2 tokens back for the flooder
    LONGS_EQUAL(1, io.lines(quiet).size());
    LONGS_EQUAL(22, be.ops.size());
}

TEST(TcsServer, DisconnectMidLineChangesNothing) {
    TcsServer tcs(io, be);
    int s = io.connect(kLocal);
    io.c[s].in = "PRESET 10 4";
    tcs.poll(0);
    io.c[s].in = "0";
    io.c[s].closed_by_peer = true;
    tcs.poll(5000000);
    tcs.poll(10000000);
    LONGS_EQUAL(0, be.ops.size());
    LONGS_EQUAL(0, tcs.clients());
    // The slot is reused by a new client with a clean buffer.
    int t = io.connect(kLocal);
    io.c[t].in = "STOP\n";
    tcs.poll(15000000);
    LONGS_EQUAL(1, be.ops.size());
    CHECK(be.ops[0] == Op::Stop);
}

TEST(TcsServer, LongLineRefusedThenNextLineWorks) {
    TcsServer tcs(io, be);
    int s = io.connect(kLocal);
    io.c[s].in = "PRESET " + std::string(600, '1');
    tcs.poll(0);
    io.c[s].in = std::string(100, '2') + "\nSTOP\n";
    tcs.poll(1000000);
    tcs.poll(2000000);
    auto l = io.lines(s);
    LONGS_EQUAL(2, l.size());
    STRCMP_EQUAL("ERR 14 line is longer than 256 bytes", l[0].c_str());
    STRCMP_EQUAL("OK STOP", l[1].c_str());
    LONGS_EQUAL(1, be.ops.size());
}

TEST(TcsServer, ClientLimitAndLocalControl) {
    TcsConfig cfg;
    cfg.max_clients = 2;
    TcsServer tcs(io, be, cfg);
    int a = io.connect(kLocal), b = io.connect(kLocal), r = io.connect(kLocal), c = io.connect(kLocal);
    tcs.poll(0);
    LONGS_EQUAL(3, tcs.clients());  // two, and the reserved slot
    CHECK(io.c[r].open);
    STRCMP_EQUAL("ERR 31 too many clients (at most 2, and the reserved slot is in use)", io.lines(c)[0].c_str());
    io.c[a].in = "CONTROL LOCAL\n";
    tcs.poll(1000000);
    io.c[b].in = "PRESET 10 40\nSTOP\n";
    tcs.poll(2000000);
    auto l = io.lines(b);
    LONGS_EQUAL(2, l.size());
    STRNCMP_EQUAL("ERR 21 PRESET: the ACU is under local control", l[0].c_str(), 45);
    STRCMP_EQUAL("OK STOP", l[1].c_str());
    LONGS_EQUAL(1, be.ops.size());
}

// Every ordinary slot held by silent clients: a command client still gets in and is answered; once
// the reserved slot's holder has been silent for a second, the next command client takes its place.
TEST(TcsServer, ReservedSlotLetsAStopIn) {
    TcsServer tcs(io, be);
    int idle[8];
    for (int& x : idle) x = io.connect(kLocal);
    tcs.poll(0);
    LONGS_EQUAL(8, tcs.clients());
    int r = io.connect(kLocal);
    io.c[r].in = "STOP\n";
    tcs.poll(5000000);
    STRCMP_EQUAL("OK STOP", io.lines(r).at(0).c_str());
    int late = io.connect(kLocal);  // the holder spoke 0.5 s ago: it keeps the slot
    tcs.poll(505000000);
    STRNCMP_EQUAL("ERR 31 too many clients", io.lines(late).at(0).c_str(), 23);
    CHECK(io.c[r].open);
    int next = io.connect(kLocal);  // silent for 1 s: it gives way
    io.c[next].in = "STOP\n";
    tcs.poll(1005000000);
    CHECK_FALSE(io.c[r].open);
    STRCMP_EQUAL("OK STOP", io.lines(next).at(0).c_str());
    LONGS_EQUAL(1, tcs.counters().reserve_replaced);
    for (int x : idle) CHECK(io.c[x].open);  // the ordinary sessions are not touched
}

TEST(TcsServer, IdleSessionsCloseSubscribedOnesStay) {
    TcsConfig cfg;
    cfg.idle_timeout_s = 2.0;
    TcsServer tcs(io, be, cfg);
    int quiet = io.connect(kLocal), sub = io.connect(kLocal), talker = io.connect(kLocal);
    io.c[sub].in = "SUBSCRIBE 1\n";
    tcs.poll(0);
    for (int k = 1; k <= 500; ++k) {  // 2.5 s of 5 ms polls; the talker sends a PING every 1 s
        if (k % 200 == 0) io.c[talker].in = "PING\n";
        tcs.poll(static_cast<std::int64_t>(k) * 5000000);
        if (k == 399) CHECK(io.c[quiet].open);  // 1.995 s: not yet
    }
    CHECK_FALSE(io.c[quiet].open);
    CHECK(io.c[sub].open);
    CHECK(io.c[talker].open);
    LONGS_EQUAL(1, tcs.counters().idle_closed);
}

// `echo STOP | nc -N`: the line and then the end of input in the same read; the command is executed
// and answered, then the session closes. A partial line at the end of input is still dropped.
TEST(TcsServer, LineThenEndOfInputIsAnswered) {
    TcsServer tcs(io, be);
    int s = io.connect(kLocal);
    io.c[s].in = "PING\nSTOP\nPRESET 10 4";
    io.c[s].closed_by_peer = true;
    tcs.poll(0);
    auto l = io.lines(s);
    LONGS_EQUAL(2, l.size());
    STRCMP_EQUAL("OK STOP", l[1].c_str());
    LONGS_EQUAL(1, be.ops.size());
    CHECK_FALSE(io.c[s].open);
    LONGS_EQUAL(0, tcs.clients());
}

// A backend whose commands complete a poll later (as the controller's do).
class LaterBackend final : public Backend {
public:
    int waiting = 0;
    Exec execute(const Request& r, char*, std::size_t) override {
        op = r.op;
        waiting = 1;
        return r.op == Op::CorrLoad ? Exec::Background : Exec::Pending;
    }
    bool completed(char* reply, std::size_t cap) override {
        if (waiting == 0 || op == Op::CorrLoad) return false;
        waiting = 0;
        std::snprintf(reply, cap, "OK %s\r\n", opName(op));
        return true;
    }
    bool backgroundDone(char* reply, std::size_t cap) override {
        if (waiting == 0 || op != Op::CorrLoad || ++polls < 2) return false;
        waiting = 0;
        std::snprintf(reply, cap, "OK CORR LOAD\r\n");
        return true;
    }
    void status(StatusSnapshot&) override {}
    Op op = Op::Ping;
    int polls = 0;
};

TEST(TcsServer, EndOfInputWaitsForTheControllersReply) {
    LaterBackend later;
    TcsServer tcs(io, later);
    int s = io.connect(kLocal);
    io.c[s].in = "STOW\n";
    io.c[s].closed_by_peer = true;
    tcs.poll(0);
    CHECK(io.c[s].open);  // the reply is owed
    tcs.poll(5000000);
    STRCMP_EQUAL("OK STOW", io.lines(s).at(0).c_str());
    CHECK_FALSE(io.c[s].open);
}

// A file read in the background: other clients' commands are served meanwhile; the reply comes
// when the worker is done.
TEST(TcsServer, BackgroundJobDoesNotHoldOthers) {
    LaterBackend later;
    TcsServer tcs(io, later);
    int s = io.connect(kLocal), t = io.connect(kLocal);
    io.c[s].in = "CORR LOAD x.corr\n";
    tcs.poll(0);
    io.c[t].in = "PING\n";
    tcs.poll(5000000);
    STRNCMP_EQUAL("OK PONG", io.lines(t).at(0).c_str(), 7);
    CHECK(io.lines(s).empty());
    tcs.poll(10000000);
    STRCMP_EQUAL("OK CORR LOAD", io.lines(s).at(0).c_str());
}

TEST(TcsServer, SubscriptionStreamsAtItsRate) {
    TcsServer tcs(io, be);
    int s = io.connect(kLocal);
    io.c[s].in = "SUBSCRIBE 10\n";
    for (int k = 0; k < 200; ++k) tcs.poll(static_cast<std::int64_t>(k) * 5000000);  // 1 s of 5 ms polls
    auto l = io.lines(s);
    int tlm = 0;
    for (auto& x : l) tlm += x.rfind("TLM utc=", 0) == 0;
    LONGS_EQUAL(10, tlm);
    STRCMP_EQUAL("OK SUBSCRIBE 10", l[0].c_str());
}

TEST_GROUP(TcsController) {};

// A PRESET is planned over ticks (docs/icd.md, "Reply latency"): the reply, with the controller's
// result, comes when the plan is installed, and the setpoints move in the next tick; all within the
// plan's bound of work units at the comms task's units a tick.
TEST(TcsController, PresetIsRepliedWhenItsPlanIsInstalledAndMovesTheNextTick) {
    sim::SimConfig cfg;
    cfg.start_stowed = false;
    cfg.real_cpu_timer = false;
    sim::SimBoard board(cfg);
    CHECK(board.init());
    fw::Command remote;  // the operator hands control to the TCS
    remote.kind = fw::Command::Kind::SetRemote;
    remote.source = fw::Source::Local;
    board.controller().submit(remote);
    for (int k = 0; k < 10; ++k) board.step();
    FakeServer io;
    ControllerBackend be(board.controller());
    TcsServer tcs(io, be);
    int s = io.connect(kLocal);
    const fw::ServoState before = board.controller().servo().state();
    io.c[s].in = "PRESET 90 80 0\n";
    const std::uint32_t arrival = board.tick();
    tcs.poll(static_cast<std::int64_t>(board.tick()) * fw::kTickNs);
    // The plan's work at most: 4 passes and the check of 49 samples, the target's checks; at the
    // comms task's units a tick, and the ticks of the 1 Hz astrometry that plan nothing.
    const int units = fw::PlanCost::pathMax(fw::ModeLimits().path_samples) + fw::PlanCost::kStart + 1;
    const int max_ticks = (units + fw::Controller::kCommandUnitsPerTick - 1) / fw::Controller::kCommandUnitsPerTick + 2;
    std::uint32_t changed = 0, replied = 0;
    for (int k = 0; k < max_ticks + 2 && !changed; ++k) {
        board.step();
        be.afterTick();
        const fw::ServoState& st = board.controller().servo().state();
        // The setpoint (the servo's velocity command also follows the settling loop at rest).
        const bool moved = std::fabs(st.commanded.az - before.commanded.az) + std::fabs(st.commanded.el - before.commanded.el) > 1e-12;
        if (moved) changed = board.tick();
        tcs.poll(static_cast<std::int64_t>(board.tick()) * fw::kTickNs);
        if (!replied && io.c[s].out.find("\r\n") != std::string::npos) replied = board.tick();
    }
    CHECK(replied > 0);
    CHECK(changed > 0);
    CHECK(replied - arrival > 2);                 // the plan took ticks, the reply waited for it
    CHECK(changed - arrival <= static_cast<std::uint32_t>(max_ticks) + 1);
    CHECK(changed == replied + 1);                // installed in the reply's tick, the setpoints move in the next
    auto l = io.lines(s);
    LONGS_EQUAL(1, l.size());
    STRCMP_EQUAL("OK PRESET 90.0000000 80.0000000 0.0000000", l[0].c_str());
    // A controller without a position refuses: the controller's reason in an ERR 51.
    sim::SimBoard cold(cfg);  // not init()ed
    cold.controller().submit(remote);
    cold.step();
    FakeServer io2;
    ControllerBackend be2(cold.controller());
    TcsServer tcs2(io2, be2);
    int s2 = io2.connect(kLocal);
    io2.c[s2].in = "PRESET 10 40\n";
    tcs2.poll(0);
    cold.step();
    be2.afterTick();
    tcs2.poll(fw::kTickNs);
    l = io2.lines(s2);
    LONGS_EQUAL(1, l.size());
    STRNCMP_EQUAL("ERR 51 PRESET refused by the controller", l[0].c_str(), 39);
    // RESET goes to the supervisor: with no fault latched there is nothing to reset, and that is OK.
    io.c[s].in = "RESET\n";
    tcs.poll(static_cast<std::int64_t>(board.tick()) * fw::kTickNs);
    board.step();
    be.afterTick();
    tcs.poll(static_cast<std::int64_t>(board.tick()) * fw::kTickNs);
    l = io.lines(s);
    STRCMP_EQUAL("OK RESET", l.back().c_str());
}

// The status says what tracks: none while idle or in a Preset; controller in Star-track, on source
// (onsource=1) only once the track has joined and the actual position is within 1 arcsec.
TEST(TcsController, StatusSaysWhatTracksAndWhenOnSource) {
    sim::SimConfig cfg;
    cfg.start_stowed = false;
    cfg.real_cpu_timer = false;
    sim::SimBoard board(cfg);
    CHECK(board.init());
    fw::Command remote;
    remote.kind = fw::Command::Kind::SetRemote;
    remote.source = fw::Source::Local;
    board.controller().submit(remote);
    board.step();
    ControllerBackend be(board.controller());
    be.afterTick();
    StatusSnapshot st;
    be.status(st);
    STRCMP_EQUAL("none", st.track);
    CHECK_FALSE(st.on_source);

    Request r;
    ParseError e;
    CHECK(parse("TRACK AZEL 100 80", r, e));
    char reply[kMaxReply];
    CHECK(be.execute(r, reply, sizeof reply) == Exec::Pending);
    bool done = false;
    for (int k = 0; k < 400 && !done; ++k) {  // the plan takes ticks (2 s at most here)
        board.step();
        be.afterTick();
        done = be.completed(reply, sizeof reply);
    }
    CHECK(done);
    STRCMP_EQUAL("OK TRACK\r\n", reply);
    for (int k = 0; k < 20; ++k) {  // the next telemetry record (10 Hz), which the status reads
        board.step();
        be.afterTick();
    }
    be.status(st);
    STRCMP_EQUAL("controller", st.track);
    CHECK_FALSE(st.on_source);  // still joining the track
    int ticks = 0;
    for (; ticks < 12000 && !st.on_source; ++ticks) {  // up to 60 s of simulated time
        board.step();
        be.afterTick();
        be.status(st);
    }
    CHECK(st.on_source);
    CHECK_FALSE(board.controller().modes().joining());
    CHECK(st.rec.tracking_error < 1.0 / 3600.0 * kD);
}

TEST_GROUP(TcsStatusLine) {};

// The fields after corrmode= are appended: a reader of the older line finds it unchanged up to there,
// and the appended ones carry the record's values in their units (m, mm/s, um, arcsec).
TEST(TcsStatusLine, AppendedFieldsFollowTheOriginalLine) {
    StatusSnapshot s;
    s.utc_ns = 1797292216912961000LL;
    s.rec.tick = 661;
    s.rec.mode = fw::Mode::Track;
    for (int i = 0; i < 6; ++i) {
        s.rec.len_main[static_cast<std::size_t>(i)] = 4.0 + 0.1 * i;
        s.rec.len_target[static_cast<std::size_t>(i)] = 4.5 + 0.1 * i;
        s.rec.speed_cmd[static_cast<std::size_t>(i)] = -0.0125 + 0.001 * i;
        s.rec.following[static_cast<std::size_t>(i)] = 1e-6 * (i + 1);
        s.rec.corrections.dl_tot[static_cast<std::size_t>(i)] = -2e-6 * i;
    }
    s.rec.corrections.del_refraction = -60.0 / 3600.0 * kD;
    s.rec.corrections.daz_model = 12.5 / 3600.0 * kD;
    s.safety = "Warning";
    s.cause = "LegLength";
    s.hpc = "tripped";
    s.hpc_cause = "AcuSync";
    s.can1 = "booting";
    char buf[kMaxReply];
    const std::size_t n = formatStatus(buf, sizeof buf, "TLM", s);
    const std::string l(buf, n);
    CHECK(l.size() < kMaxReply - 1);  // not cut: ends in its line end
    STRCMP_EQUAL("\r\n", l.substr(l.size() - 2).c_str());
    const std::size_t tail = l.find(" corrmode=radio ");
    CHECK(tail != std::string::npos);
    STRCMP_EQUAL(" corrmode=radio tgt=4.500000,4.600000,4.700000,4.800000,4.900000,5.000000 "
                 "spd_mm_s=-12.500,-11.500,-10.500,-9.500,-8.500,-7.500 ferr_um=1.0,2.0,3.0,4.0,5.0,6.0 "
                 "corr_arcsec=-60.00,0.00,0.00,0.00,0.00,12.50,0.00 dl_um=-0.0,-2.0,-4.0,-6.0,-8.0,-10.0 "
                 "safety=Warning cause=LegLength hpc=tripped hpc_cause=AcuSync eop=none log_drop=0 clock_steps=0 sky_behind_s=0.000 can=none,booting\r\n",
                 l.substr(tail).c_str());
    STRNCMP_EQUAL("TLM utc=1797292216.912961 t=0.000 tick=661 mode=track cmd=", l.c_str(), 58);
    CHECK(l.find(" len=4.000000,4.100000,4.200000,4.300000,4.400000,4.500000 track_err_arcsec=") != std::string::npos);
}

// The longest line the fields can make (every number at its widest sign and digits) still fits.
TEST(TcsStatusLine, WidestLineFits) {
    StatusSnapshot s;
    s.utc_ns = 4999999999999999999LL;
    s.rec.mode = fw::Mode::Protrack;
    s.rec.tick = 4000000000u;
    s.rec.time_ns = 999999999999999LL;
    s.rec.cmd_az = s.rec.act_az = -359.9999999 * kD;
    s.rec.cmd_hexpol = s.rec.act_hexpol = s.rec.cmd_skypol = s.rec.act_skypol = -179.9999999 * kD;
    s.rec.tracking_error = 9999.0 / 3600.0 * kD;
    s.rec.time_to_limit_s = 99999.9;
    s.rec.faults = 0xFFFFFFFFu;
    for (std::size_t i = 0; i < 6; ++i) {
        s.rec.len_main[i] = s.rec.len_target[i] = 6.2;
        s.rec.speed_cmd[i] = -0.099999;
        s.rec.following[i] = -0.0099999;
        s.rec.corrections.dl_tot[i] = -0.0099999;
    }
    s.rec.corrections.del_refraction = s.rec.corrections.daz_ot = s.rec.corrections.del_ot = -7200.0 / 3600.0 * kD;
    s.rec.corrections.daz_it = s.rec.corrections.del_it = s.rec.corrections.daz_model = -7200.0 / 3600.0 * kD;
    s.rec.corrections.del_model = -7200.0 / 3600.0 * kD;
    s.track = "controller";
    s.corr_enabled = 0xFF;
    s.optical = true;
    s.safety = "Recovery";
    s.cause = "MainAuxPointing";
    s.eop = "predicted";
    s.log_dropped = s.clock_steps = 4294967295u;
    s.sky_behind_s = -1e12;  // printed as -10000000.000 at most
    s.can0 = s.can1 = "passive";  // the longest bus state
    char buf[kMaxReply];
    const std::size_t n = formatStatus(buf, sizeof buf, "OK STATUS", s);
    CHECK(n < kMaxReply - 1);
    STRCMP_EQUAL("\r\n", std::string(buf + n - 2, 2).c_str());
}

// ---- the servo's fault latch, INFO, SYNC, GUIDE, SITE while moving --------------------------------

namespace {
struct RemoteBoard {
    sim::SimConfig cfg;
    std::unique_ptr<sim::SimBoard> board;
    RemoteBoard() {
        cfg.start_stowed = false;
        cfg.real_cpu_timer = false;
        board.reset(new sim::SimBoard(cfg));
        CHECK(board->init());
        fw::Command remote;
        remote.kind = fw::Command::Kind::SetRemote;
        remote.source = fw::Source::Local;
        board->controller().submit(remote);
        for (int k = 0; k < 10; ++k) board->step();
    }
    std::uint32_t servoFaults() const { return board->controller().servo().state().faults; }
    void steps(int n) {
        for (int k = 0; k < n; ++k) board->step();
    }
    fw::CommandResult reset() {
        fw::Command c;
        c.kind = fw::Command::Kind::Reset;
        c.source = fw::Source::Remote;
        CHECK(board->controller().submit(c));
        board->step();
        return board->controller().lastResult();
    }
};

// One ICD command through the backend, ticking until it is answered; the reply without its line end.
std::string icd(RemoteBoard& rb, ControllerBackend& be, const char* line) {
    Request r;
    ParseError e;
    if (!parse(line, r, e)) return std::string("parse: ") + e.reason;
    char reply[kMaxReply] = {};
    Exec x = be.execute(r, reply, sizeof reply);
    for (int k = 0; k < 400 && x == Exec::Pending; ++k) {  // a plan takes ticks: 2 s at most
        rb.board->step();
        be.afterTick();
        if (be.completed(reply, sizeof reply)) x = Exec::Done;
    }
    std::string s = reply;
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    return s;
}

double infoField(const std::string& info, const char* key, int index) {
    const std::string k = std::string(key) + "=";
    std::size_t p = info.find(k);
    if (p == std::string::npos) return NAN;
    p += k.size();
    for (int i = 0; i < index; ++i) p = info.find(',', p) + 1;
    return std::atof(info.c_str() + p);
}
}  // namespace

// The servo latches a drive fault; the bit stays while its cause persists, even through a reset
// request, and a RESET clears it once the cause is gone (the drive reset with it).
TEST(TcsController, ServoFaultLatchClearsOnResetOnceTheCauseIsGone) {
    RemoteBoard rb;
    LONGS_EQUAL(0, rb.servoFaults());
    rb.board->plants()[2].injectFault(0x2310);
    rb.steps(20);
    CHECK(rb.servoFaults() & fw::kFaultDrive);
    // A reset request of the servo alone (the drive still in Fault): the cause persists, the bit stays.
    rb.board->controller().servo().requestFaultReset();
    rb.steps(5);
    CHECK(rb.servoFaults() & fw::kFaultDrive);
    // The drive leaves Fault without a controller reset: the cause is gone, the bit stays latched.
    CHECK(rb.board->drive(2).faultReset() == hal::Status::Ok);
    rb.steps(20);
    CHECK(rb.board->drive(2).state() != hal::DriveState::Fault);
    CHECK(rb.servoFaults() & fw::kFaultDrive);
    // RESET through the controller: cleared.
    CHECK(rb.reset() == fw::CommandResult::Ok);
    rb.steps(20);
    LONGS_EQUAL(0, rb.servoFaults());
}

// The ICD's RESET on a drive fault raised by the simulation: faults go from nonzero to 0.
TEST(TcsController, IcdResetClearsADriveFault) {
    RemoteBoard rb;
    ControllerBackend be(rb.board->controller());
    rb.board->plants()[0].injectFault(0x2310);
    for (int k = 0; k < 20; ++k) {
        rb.board->step();
        be.afterTick();
    }
    StatusSnapshot st;
    be.status(st);
    CHECK(st.rec.faults != 0);
    STRCMP_EQUAL("OK RESET", icd(rb, be, "RESET").c_str());
    for (int k = 0; k < 40; ++k) {
        rb.board->step();
        be.afterTick();
    }
    be.status(st);
    LONGS_EQUAL(0, st.rec.faults);
}

// INFO reports the site, sync and offsets and the stow state; SITE is refused while the mount moves.
TEST(TcsController, InfoAndSiteRefusedWhileMoving) {
    RemoteBoard rb;
    ControllerBackend be(rb.board->controller());
    std::string info = icd(rb, be, "INFO");
    STRNCMP_EQUAL("OK INFO site=19.5360000,-155.5760000,3396.0 dut1=0.000000 sync_arcsec=0.000,0.000", info.c_str(), 81);
    CHECK(info.find("stowed=0") != std::string::npos);
    STRNCMP_EQUAL("OK TRACK", icd(rb, be, "TRACK AZEL 100 80").c_str(), 8);
    STRNCMP_EQUAL("ERR 50 SITE refused: the mount is moving", icd(rb, be, "SITE 51.47 0 39.1").c_str(), 40);
    STRNCMP_EQUAL("OK INFO site=19.5360000,-155.5760000,3396.0", icd(rb, be, "INFO").c_str(), 43);
    STRCMP_EQUAL("OK STOP", icd(rb, be, "STOP").c_str());
    for (int k = 0; k < 4000 && (rb.board->controller().modes().moving() || rb.board->controller().commandPending()); ++k) {
        rb.board->step();
        be.afterTick();
    }
    CHECK_FALSE(rb.board->controller().modes().moving());
    STRCMP_EQUAL("OK SITE 51.470000 0.000000 39.1", icd(rb, be, "SITE 51.47 0 39.1").c_str());
    // Parser: SYNC and GUIDE arguments are checked like every command's.
    Request r;
    ParseError e;
    CHECK_FALSE(parse("SYNC RADEC 24 10", r, e));
    LONGS_EQUAL(static_cast<int>(ErrCode::OutOfRange), static_cast<int>(e.code));
    CHECK_FALSE(parse("GUIDE 601 0", r, e));
    LONGS_EQUAL(static_cast<int>(ErrCode::OutOfRange), static_cast<int>(e.code));
    CHECK_FALSE(parse("SYNC", r, e));
    CHECK(parse("SYNC CLEAR", r, e));
    CHECK(r.sync_clear);
}

// GUIDE adds to the offsets in force, only in a track, and its reply is the new total; SYNC while on
// source keeps the setpoint (nothing moves) and reports the sync offset INFO then shows.
TEST(TcsController, GuideAddsOffsetsAndSyncKeepsTheSetpoint) {
    RemoteBoard rb;
    ControllerBackend be(rb.board->controller());
    STRNCMP_EQUAL("ERR 50 GUIDE refused by the controller: offsets only", icd(rb, be, "GUIDE 5 0").c_str(), 52);
    STRNCMP_EQUAL("OK TRACK", icd(rb, be, "TRACK AZEL 100 80").c_str(), 8);
    StatusSnapshot st;
    for (int k = 0; k < 12000; ++k) {
        rb.board->step();
        be.afterTick();
        be.status(st);
        if (st.on_source) break;
    }
    CHECK(st.on_source);
    STRCMP_EQUAL("OK GUIDE offset_arcsec=5.000,-2.000", icd(rb, be, "GUIDE 5 -2").c_str());
    STRCMP_EQUAL("OK GUIDE offset_arcsec=7.500,-2.000", icd(rb, be, "GUIDE 2.5 0").c_str());
    std::string info = icd(rb, be, "INFO");
    DOUBLES_EQUAL(7.5, infoField(info, "offset_arcsec", 0), 1e-9);
    // Beyond the 2 deg total: refused, nothing changed.
    for (int k = 0; k < 12; ++k) icd(rb, be, "GUIDE 600 0");
    CHECK(icd(rb, be, "GUIDE 600 0").rfind("ERR 50", 0) == 0);
    info = icd(rb, be, "INFO");
    CHECK(infoField(info, "offset_arcsec", 0) <= 7200.0);
    // A star near the zenith: RA about the local sidereal time, Dec about the latitude.
    double last = 0;
    CHECK(kin::localApparentSiderealTime(rb.board->clock().utcNs(), 0.0, kin::kMaunaLoa.lon_rad, &last) != kin::TimeStatus::BadDate);
    const double ra_h = std::fmod(last / kD / 15.0 + 0.05, 24.0);
    char cmd[96];
    std::snprintf(cmd, sizeof cmd, "TRACK RADEC %.6f 19.2", ra_h);
    STRNCMP_EQUAL("OK TRACK", icd(rb, be, cmd).c_str(), 8);
    for (int k = 0; k < 12000; ++k) {
        rb.board->step();
        be.afterTick();
        be.status(st);
        if (st.on_source) break;
    }
    CHECK(st.on_source);
    const fw::Setpoint before = rb.board->controller().modes().current();
    std::snprintf(cmd, sizeof cmd, "SYNC RADEC %.6f 19.201", std::fmod(ra_h + 0.0004, 24.0));
    const std::string r = icd(rb, be, cmd);
    STRNCMP_EQUAL("OK SYNC sync_arcsec=", r.c_str(), 20);
    const double saz = infoField(r, "sync_arcsec", 0), sel = infoField(r, "sync_arcsec", 1);
    CHECK(std::hypot(saz, sel) > 3.0);  // 0.0004 h and 0.001 deg away: several arcsec
    info = icd(rb, be, "INFO");
    DOUBLES_EQUAL(saz, infoField(info, "sync_arcsec", 0), 1e-3);
    DOUBLES_EQUAL(sel, infoField(info, "sync_arcsec", 1), 1e-3);
    rb.board->step();
    be.afterTick();
    const fw::Setpoint after = rb.board->controller().modes().current();
    // One tick of tracking (about 0.08 arcsec at most) and nothing else: the sync moved nothing.
    CHECK(std::fabs(after.angles.el - before.angles.el) < 0.5 / 3600.0 * kD);
    CHECK(std::fabs(std::remainder(after.angles.az - before.angles.az, 2 * M_PI)) * std::cos(after.angles.el) < 0.5 / 3600.0 * kD);
    be.status(st);
    STRCMP_EQUAL("controller", st.track);
    STRCMP_EQUAL("OK SYNC sync_arcsec=0.000,0.000", icd(rb, be, "SYNC CLEAR").c_str());
}
