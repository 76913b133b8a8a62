// The TCS thread's bridge to the 5 ms loop (firmware/tcs/loop_bridge): the SPSC ring (order, full,
// wrap-around, two threads), the triple buffer (newest whole value, never torn, two threads), and the
// protocol between the server's BridgeBackend and the loop's LoopPump (a Done reply keeps its place
// among the session's lines, Pending and its later reply, a Busy backend retried by the loop, the
// status published each tick, the reply ring never overfilled, no heap in the loop's pump).
#include <atomic>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "firmware/tcs/loop_bridge.hpp"
#include "tests/support/alloc_counter.hpp"

#include "CppUTest/TestHarness.h"

using namespace fw::tcs;

namespace {

// One scripted connection (slot 0) for the server.
class OneClient final : public hal::StreamServer {
public:
    std::string in, out;
    bool fresh = true, open = true;
    int accept(std::uint32_t& peer) override {
        if (!fresh) return -1;
        fresh = false;
        peer = 0x7F000001u;
        return 0;
    }
    long read(int, char* buf, std::size_t n) override {
        if (!open) return -1;
        const std::size_t k = in.size() < n ? in.size() : n;
        std::memcpy(buf, in.data(), k);
        in.erase(0, k);
        return static_cast<long>(k);
    }
    long write(int, const char* buf, std::size_t n) override {
        out.append(buf, n);
        return static_cast<long>(n);
    }
    void close(int) override { open = false; }
    std::vector<std::string> lines() {
        std::vector<std::string> v;
        std::size_t p;
        while ((p = out.find("\r\n")) != std::string::npos) {
            v.push_back(out.substr(0, p));
            out.erase(0, p + 2);
        }
        return v;
    }
};

// The loop-side backend: INFO answered at once (Done), PRESET queued (Pending, its reply after the
// next afterTick()), `busy` ticks of Busy first; counts what it executed; its status carries a tick.
class LoopSide final : public Backend {
public:
    int busy = 0, executed = 0;
    bool queued = false, taken = false;
    std::uint32_t tick = 0;
    Exec execute(const Request& r, char* reply, std::size_t cap) override {
        if (busy > 0) {
            --busy;
            return Exec::Busy;
        }
        ++executed;
        if (r.op == Op::Preset) {
            queued = true;
            return Exec::Pending;
        }
        std::snprintf(reply, cap, "OK %s tick=%u\r\n", opName(r.op), static_cast<unsigned>(tick));
        return Exec::Done;
    }
    void afterTick() { taken = queued; }
    bool completed(char* reply, std::size_t cap) override {
        if (!taken) return false;
        queued = taken = false;
        std::snprintf(reply, cap, "OK PRESET\r\n");
        return true;
    }
    void status(StatusSnapshot& s) override { s.rec.tick = tick; }
};

struct Wide {  // a value that a torn read would show: every field the same
    std::uint64_t v[32];
};

Request req(Op op) {
    Request r;
    r.op = op;
    return r;
}

}  // namespace

TEST_GROUP(SpscRing) {};

TEST(SpscRing, KeepsOrderRefusesWhenFullAndWrapsAround) {
    SpscRing<int, 4> r;
    LONGS_EQUAL(4, r.space());
    CHECK(r.front() == nullptr);
    for (int i = 0; i < 4; ++i) CHECK(r.push(i));
    CHECK_FALSE(r.push(99));  // full: refused, nothing overwritten
    LONGS_EQUAL(0, r.space());
    int v = -1;
    for (int i = 0; i < 4; ++i) {
        CHECK(r.pop(v));
        LONGS_EQUAL(i, v);
    }
    CHECK_FALSE(r.pop(v));
    // Many times round the 4 slots: the indices grow past N, the order stays.
    for (int i = 0; i < 1000; ++i) {
        CHECK(r.push(i));
        CHECK(r.push(i + 10000));
        LONGS_EQUAL(i, *r.front());
        r.drop();
        CHECK(r.pop(v));
        LONGS_EQUAL(i + 10000, v);
    }
    LONGS_EQUAL(4, r.space());
}

TEST(SpscRing, TwoThreadsPassEveryValueOnceInOrder) {
    static SpscRing<std::uint64_t, 8> r;
    constexpr std::uint64_t kN = 200000;
    std::thread producer([] {
        for (std::uint64_t i = 1; i <= kN;)
            if (r.push(i)) ++i;  // full: the producer goes on later, as the loop does next tick
    });
    std::uint64_t expect = 1, got = 0, wrong = 0;
    while (expect <= kN) {
        if (!r.pop(got)) continue;
        if (got != expect) ++wrong;
        expect = got + 1;
    }
    producer.join();
    LONGS_EQUAL(0, wrong);
    CHECK_FALSE(r.pop(got));
}

TEST_GROUP(TripleBuffer) {};

TEST(TripleBuffer, ReaderGetsTheNewestPublishedValue) {
    TripleBuffer<int> b;
    LONGS_EQUAL(0, b.read());  // nothing published: T()
    b.back() = 1;
    b.publish();
    LONGS_EQUAL(1, b.read());
    LONGS_EQUAL(1, b.read());  // nothing new: the same again
    for (int i = 2; i <= 5; ++i) {
        b.back() = i;
        b.publish();
    }
    LONGS_EQUAL(5, b.read());  // the newest, the ones between skipped
    b.back() = 6;
    b.publish();
    LONGS_EQUAL(6, b.read());
}

TEST(TripleBuffer, TwoThreadsNeverSeeATornOrOlderValue) {
    static TripleBuffer<Wide> b;
    static std::atomic<bool> done{false};
    std::thread writer([] {
        for (std::uint64_t n = 1; n <= 100000; ++n) {
            Wide& w = b.back();
            for (std::uint64_t& x : w.v) x = n;
            b.publish();
        }
        done.store(true);
    });
    std::uint64_t torn = 0, backwards = 0, last = 0;
    while (!done.load()) {
        const Wide& w = b.read();
        for (std::uint64_t x : w.v) torn += x != w.v[0];
        backwards += w.v[0] < last;
        last = w.v[0];
    }
    writer.join();
    LONGS_EQUAL(0, torn);
    LONGS_EQUAL(0, backwards);
    LONGS_EQUAL(100000, b.read().v[0]);
}

TEST_GROUP(LoopBridge) {
    LoopBridge bridge;
    BridgeBackend thread_side{bridge};
    LoopSide loop_side;
    LoopPump pump{bridge, loop_side};
    char text[kMaxReply] = {};
};

TEST(LoopBridge, DoneReplyComesBackAfterTheLoopsTick) {
    CHECK(thread_side.execute(req(Op::Info), text, sizeof text) == Exec::Forwarded);
    CHECK(thread_side.forwarded(text, sizeof text) == Exec::Forwarded);  // the loop has not run yet
    LONGS_EQUAL(0, loop_side.executed);
    loop_side.tick = 7;
    pump.poll(0);
    LONGS_EQUAL(1, loop_side.executed);
    CHECK(thread_side.forwarded(text, sizeof text) == Exec::Done);
    STRCMP_EQUAL("OK INFO tick=7\r\n", text);
    CHECK(thread_side.forwarded(text, sizeof text) == Exec::Forwarded);  // taken once
    LONGS_EQUAL(1, static_cast<long>(pump.counters().requests));
}

TEST(LoopBridge, PendingThenItsReplyAfterTheControllerTookIt) {
    CHECK(thread_side.execute(req(Op::Preset), text, sizeof text) == Exec::Forwarded);
    pump.poll(0);
    CHECK(thread_side.forwarded(text, sizeof text) == Exec::Pending);
    CHECK_FALSE(thread_side.completed(text, sizeof text));
    loop_side.afterTick();
    pump.poll(5000000);
    CHECK(thread_side.completed(text, sizeof text));
    STRCMP_EQUAL("OK PRESET\r\n", text);
}

TEST(LoopBridge, BusyBackendIsRetriedByTheLoopNotLost) {
    loop_side.busy = 3;
    CHECK(thread_side.execute(req(Op::Info), text, sizeof text) == Exec::Forwarded);
    for (int k = 0; k < 3; ++k) {
        pump.poll(k);
        CHECK(thread_side.forwarded(text, sizeof text) == Exec::Forwarded);
    }
    pump.poll(3);
    CHECK(thread_side.forwarded(text, sizeof text) == Exec::Done);
    LONGS_EQUAL(3, pump.counters().busy_retries);
    LONGS_EQUAL(1, loop_side.executed);
}

TEST(LoopBridge, FullRequestRingIsBusyForTheServer) {
    for (std::size_t k = 0; k < LoopBridge::kRequests; ++k)
        CHECK(thread_side.execute(req(Op::Info), text, sizeof text) == Exec::Forwarded);
    CHECK(thread_side.execute(req(Op::Info), text, sizeof text) == Exec::Busy);
}

TEST(LoopBridge, ReplyRingIsNeverOverfilled) {
    // A server that never collects: the loop stops taking requests once the ring could not hold the
    // reply, and executes them later, none lost.
    for (int round = 0; round < 20; ++round) {
        (void)thread_side.execute(req(Op::Info), text, sizeof text);
        pump.poll(round);
    }
    CHECK(bridge.replies.space() >= 1);
    const long executed = loop_side.executed;
    CHECK(executed < 20);
    int collected = 0;
    for (int round = 0; round < 40; ++round) {
        if (thread_side.forwarded(text, sizeof text) == Exec::Done) ++collected;
        pump.poll(100 + round);
    }
    while (thread_side.forwarded(text, sizeof text) == Exec::Done) ++collected;
    LONGS_EQUAL(loop_side.executed, collected);
}

TEST(LoopBridge, StatusIsTheLoopsLastPublished) {
    StatusSnapshot s;
    thread_side.status(s);
    LONGS_EQUAL(0, s.rec.tick);
    loop_side.tick = 41;
    pump.poll(0);
    loop_side.tick = 42;
    pump.poll(5000000);
    thread_side.status(s);
    LONGS_EQUAL(42, s.rec.tick);
}

TEST(LoopBridge, ReplyLinesReachTheLoopAFewATick) {
    for (int k = 0; k < 10; ++k) CHECK(thread_side.postReply(0x7F000001u, "DUT1 0.1", "OK DUT1\r\n", 9));
    pump.poll(0);  // no event log: taken and dropped, kLogLinesPerTick of them
    LONGS_EQUAL(static_cast<long>(LoopBridge::kLogLines - 10 + LoopPump::kLogLinesPerTick), bridge.log_lines.space());
    for (std::size_t k = 0; k < LoopBridge::kLogLines; ++k) (void)thread_side.postReply(1, "X", "OK\r\n", 4);
    CHECK(bridge.log_dropped.load() > 0);  // full: counted, never waited for
}

TEST(LoopBridge, LoopsPumpMakesNoHeapCall) {
    (void)thread_side.execute(req(Op::Preset), text, sizeof text);
    testsupport::AllocationScope heap;
    for (int k = 0; k < 50; ++k) {
        pump.poll(k);
        loop_side.afterTick();
    }
    LONGS_EQUAL(0, heap.count());
}

// The server on the thread side: a Done reply (INFO) keeps its place before the lines after it
// (PING is answered by the server itself), as when the server called the controller directly.
TEST(LoopBridge, ServerKeepsTheSessionsReplyOrder) {
    OneClient io;
    TcsServer tcs(io, thread_side);
    io.in = "INFO\nPING\n";
    tcs.poll(0);
    CHECK(io.lines().empty());  // INFO is in the loop; PING waits behind it
    pump.poll(0);
    tcs.poll(1000000);
    const std::vector<std::string> l = io.lines();
    LONGS_EQUAL(2, l.size());
    STRNCMP_EQUAL("OK INFO", l.at(0).c_str(), 7);
    STRNCMP_EQUAL("OK PONG", l.at(1).c_str(), 7);
}

// A Pending command (PRESET): its reply once the loop has taken it. A query (INFO) meanwhile is
// answered first, a second command (STOW) waits for the reply: as when the server called the
// controller directly.
TEST(LoopBridge, ServerPendingCommandsPassOneAtATime) {
    OneClient io;
    TcsServer tcs(io, thread_side);
    io.in = "PRESET 120 45 0\nINFO\nSTOW\n";
    tcs.poll(0);
    pump.poll(0);  // PRESET executed: Pending
    tcs.poll(1000000);  // INFO forwarded, STOW waits for PRESET's reply
    LONGS_EQUAL(1, loop_side.executed);
    loop_side.afterTick();
    pump.poll(5000000);  // PRESET's reply; INFO executed
    LONGS_EQUAL(2, loop_side.executed);
    tcs.poll(6000000);  // OK INFO, OK PRESET; STOW forwarded
    pump.poll(10000000);
    tcs.poll(11000000);
    const std::vector<std::string> l = io.lines();
    LONGS_EQUAL(3, l.size());
    STRNCMP_EQUAL("OK INFO", l.at(0).c_str(), 7);
    STRCMP_EQUAL("OK PRESET", l.at(1).c_str());
    STRNCMP_EQUAL("OK STOW", l.at(2).c_str(), 7);
    LONGS_EQUAL(3, loop_side.executed);
}
