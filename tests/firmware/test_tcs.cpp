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

TEST(TcsServer, OutsideTheAllowlistReadsStatusButCannotMove) {
    TcsServer tcs(io, be);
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
    int a = io.connect(kLocal), b = io.connect(kLocal), c = io.connect(kLocal);
    tcs.poll(0);
    LONGS_EQUAL(2, tcs.clients());
    STRCMP_EQUAL("ERR 31 too many clients (at most 2)", io.lines(c)[0].c_str());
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

// A PRESET arriving before tick k is taken by tick k's comms task and moves the setpoints in tick k+1:
// one tick (5 ms) from the poll that read it. The reply carries the controller's result.
TEST(TcsController, PresetReachesTheSetpointsWithinOneTick) {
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
    std::uint32_t changed = 0;
    for (int k = 0; k < 5 && !changed; ++k) {
        board.step();
        be.afterTick();
        const fw::ServoState& st = board.controller().servo().state();
        bool moved = false;
        for (int i = 0; i < 6; ++i) moved |= std::fabs(st.command[i] - before.command[i]) > 1e-9;
        if (moved) changed = board.tick();
    }
    CHECK(changed > 0);
    CHECK(changed - arrival <= 2);  // step() counts the tick after it ran: tick k+1 ran -> tick() = k+2
    tcs.poll(static_cast<std::int64_t>(board.tick()) * fw::kTickNs);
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
    board.step();
    be.afterTick();
    CHECK(be.completed(reply, sizeof reply));
    STRCMP_EQUAL("OK TRACK\r\n", reply);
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
