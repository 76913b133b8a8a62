// libFuzzer target for every CAN decoder: CANopen frames, PDOs, the candump log parser, and the master's
// dispatch with the CiA 402 / 406 / 401 drivers and the sensor adapter behind it (not part of the
// unit-test build: .cc). make test runs it for a few seconds (scripts/fuzz.sh --group fuzz_can_decoders);
// seed corpus tests/fuzz/corpus/fuzz_can_decoders/.
// Input: the raw text for the log parser, and as a sequence of 13-byte records (identifier u32 with its
// EFF/RTR/ERR flag bits, DLC byte taken 0..15, 8 data bytes) -> frames. Invariants: no crash or sanitizer
// report; each decoder accepts a frame exactly when its rule below (written here from docs/can.md, not
// from the code) says so, and an accepted PDO or heartbeat encodes back to the same frame; a log line is
// accepted only with DLC <= 8; a fresh network (two buses, the master and its drivers) for every input,
// so that a failure replays from its input alone.
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include "firmware/canopen/frames.hpp"
#include "firmware/canopen/mount_network.hpp"
#include "firmware/canopen/pdo.hpp"
#include "hal/can_log.hpp"
#include "host-sim/sim/sim_can_bus.cpp"  // the in-process bus (simulation: not in the loop libraries)

using namespace fw::canopen;

// A broken invariant names itself (FILE:LINE and the condition) before the abort that libFuzzer reports.
#define check(c) ((c) ? (void)0 : (std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #c), std::abort()))

namespace {
struct ZeroClock final : hal::Clock {
    std::int64_t t = 0;
    std::int64_t monotonicNs() const override { return t; }
    std::int64_t utcNs() const override { return t; }
    hal::Status waitUntil(std::int64_t d) override { t = d; return hal::Status::Ok; }
};

// An 11-bit data frame (no EFF, RTR or ERR flag) whose identifier is FN + a node 1..127, with DLC dlc.
// (bits 11-28 of a standard frame's id word are not part of its identifier: CanFrame::cobId()).
bool stdFrame(const hal::CanFrame& f) { return (f.id & 0xE0000000u) == 0; }
bool cobOf(const hal::CanFrame& f, std::uint32_t fn, std::uint8_t dlc) {
    const std::uint32_t node = f.id & 0x7Fu;
    return stdFrame(f) && (f.id & 0x780u) == fn && node >= 1 && node <= 127 && f.dlc == dlc;
}
bool sameFrame(const hal::CanFrame& a, const hal::CanFrame& b) {
    if ((a.id & 0xE00007FFu) != (b.id & 0xE00007FFu) || a.dlc != b.dlc) return false;
    for (std::size_t k = 0; k < a.dlc && k < 8; ++k)
        if (a.data[k] != b.data[k]) return false;
    return true;
}

void decoders(const hal::CanFrame& f) {
    const std::uint8_t node = static_cast<std::uint8_t>(f.id & 0x7F);
    const std::uint8_t b0 = f.data[0];
    {   // NMT: 0x000, DLC 2, a known command, node 0..127
        NmtCommand c;
        std::uint8_t n = 0xFF;
        const bool want = stdFrame(f) && (f.id & 0x7FF) == 0 && f.dlc == 2 && f.data[1] <= 127 &&
                          (b0 == 0x01 || b0 == 0x02 || b0 == 0x80 || b0 == 0x81 || b0 == 0x82);
        const bool got = decodeNmt(f, c, n);
        check(got == want);
        if (got) check(n == f.data[1] && static_cast<std::uint8_t>(c) == b0 && sameFrame(nmtFrame(c, n), f));
    }
    {   // Heartbeat: 0x700 + node, DLC 1, a known NMT state
        std::uint8_t n = 0;
        NmtState s;
        const bool want = cobOf(f, 0x700, 1) && (b0 == 0x00 || b0 == 0x04 || b0 == 0x05 || b0 == 0x7F);
        const bool got = decodeHeartbeat(f, n, s);
        check(got == want);
        if (got) check(n == node && sameFrame(heartbeatFrame(n, s), f));
    }
    {   // EMCY: 0x080 + node (not SYNC), DLC 8
        std::uint8_t n = 0;
        Emcy e;
        const bool got = decodeEmcy(f, n, e);
        check(got == cobOf(f, 0x080, 8));
        if (got) check(n == node && sameFrame(emcyFrame(n, e), f));
    }
    check(isSync(f) == (stdFrame(f) && (f.id & 0x7FF) == 0x080 && f.dlc == 0));
    for (int dir = 0; dir < 2; ++dir) {  // SDO: expedited only, DLC 8
        const bool server = dir == 1;
        std::uint8_t n = 0;
        SdoMessage m;
        bool want = cobOf(f, server ? 0x580 : 0x600, 8);
        if (want && b0 != 0x80) {
            if (server) want = b0 == 0x60 || ((b0 & 0xF0) == 0x40 && (b0 & 0x02));
            else want = b0 == 0x40 || ((b0 & 0xF0) == 0x20 && (b0 & 0x02));
        }
        const bool got = decodeSdo(f, server, n, m);
        check(got == want);
        if (got) {
            check(n == node);
            if (m.kind == SdoKind::DownloadRequest || m.kind == SdoKind::UploadResponse) check(m.size <= 4);
            if (m.kind == SdoKind::DownloadRequest) check(m.size >= 1);
        }
    }
    {   // PDOs: the drive's RPDO1 0x200 + node DLC 7, its TPDO1 0x180 + node DLC 7, the encoder's 0x180 DLC 4,
        // the I/O card's 0x180 DLC 4; each accepted frame encodes back to itself
        DriveRpdo r;
        const bool gr = decodeDriveRpdo(f, r);
        check(gr == cobOf(f, 0x200, 7));
        if (gr) check(sameFrame(encodeDriveRpdo(node, r), f));
        DriveTpdo t;
        const bool gt = decodeDriveTpdo(f, t);
        check(gt == cobOf(f, 0x180, 7));
        if (gt) check(sameFrame(encodeDriveTpdo(node, t), f));
        std::uint32_t pos = 0;
        const bool ge = decodeEncoderTpdo(f, pos);
        check(ge == cobOf(f, 0x180, 4));
        if (ge) check(sameFrame(encodeEncoderTpdo(node, pos), f));
        hal::LimitSnapshot s;
        const bool gi = decodeIoTpdo(f, s);
        check(gi == cobOf(f, 0x180, 4));
        if (gi) {  // the unused bits are not carried: compare the used ones
            const hal::CanFrame back = encodeIoTpdo(node, s);
            check((back.id & 0x7FF) == (f.id & 0x7FF) && back.dlc == 4 && back.data[0] == f.data[0] && (back.data[1] & 0x0F) == (f.data[1] & 0x0F) &&
                  (back.data[2] & 0x3F) == (f.data[2] & 0x3F) && (back.data[3] & 0xBF) == (f.data[3] & 0xBF));
        }
    }
    {   // sensor values: channels 1..28, 0x8000 is no reading, anything else a finite value
        const int ch = static_cast<int>(f.data[3] % 32);  // 0 and 29-31: out of range
        const std::int16_t raw = static_cast<std::int16_t>(f.data[1] | (f.data[2] << 8));
        double si = NAN;
        const bool got = sensorFromWire(ch, raw, si);
        check(got == (ch >= 1 && ch <= 28 && raw != -32768));
        if (got) check(std::isfinite(si));
        // TPDO1-4 at 0x180/0x280/0x380/0x480 + node, TPDO5-7 at 0x200/0x300/0x400 + node
        const std::uint32_t cobs[7] = {0x1A1, 0x2A1, 0x3A1, 0x4A1, 0x221, 0x321, 0x421};
        int want = -1;
        for (int k = 0; k < 7; ++k)
            if (f.id == cobs[k]) want = k;  // the identifier word as a whole
        check(sensorTpdoIndex(0x21, f.id) == want);
    }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    hal::CanLogEntry e;
    if (hal::parseCanLogLine(reinterpret_cast<const char*>(data), size, e)) check(e.frame.dlc <= 8);
    // A fresh network for every input (the same storage, constructed anew).
    static std::optional<ZeroClock> clock;
    static std::optional<sim::SimCanNetwork> n0, n1;
    static std::optional<MountNetwork> net;
    net.reset(); n0.reset(); n1.reset();
    clock.emplace();
    n0.emplace("can0", *clock);
    n1.emplace("can1", *clock);
    sim::SimCanBus* m0 = n0->attach();
    sim::SimCanBus* m1 = n1->attach();
    sim::SimCanBus* j0 = n0->attach();
    sim::SimCanBus* j1 = n1->attach();
    check(m0 && m1 && j0 && j1);
    net.emplace(*m0, *m1);
    net->startBoot(0);
    constexpr std::size_t kRec = 13;
    for (std::size_t i = 0; i + kRec <= size; i += kRec) {
        hal::CanFrame f;
        f.id = static_cast<std::uint32_t>(data[i]) | (static_cast<std::uint32_t>(data[i + 1]) << 8) |
               (static_cast<std::uint32_t>(data[i + 2]) << 16) | (static_cast<std::uint32_t>(data[i + 3]) << 24);
        if (!(f.id & hal::CanFrame::kExtFlag) && (data[i + 3] & 0x10) == 0) f.id &= 0xE00007FFu;  // mostly 11-bit
        f.dlc = static_cast<std::uint8_t>(data[i + 4] & 0x0F);  // 0..15: CAN FD lengths and garbage too
        for (std::size_t k = 0; k < 8; ++k) f.data[k] = data[i + 5 + k];
        decoders(f);
        ((data[i + 4] & 0x80) ? j1 : j0)->send(f);
        clock->t += 1'000'000;
        net->poll(clock->t);
        net->cycle(clock->t);
        hal::CanRxFrame rx;
        while (j0->receive(rx)) {}
        while (j1->receive(rx)) {}
    }
    hal::TemperatureSnapshot ts;
    net->sensors().read(ts);  // the sensor adapter behind the dispatch (TPDOs 0x1A1.., 0x221..)
    hal::WeatherReading wr;
    net->sensors().read(wr);
    Event ev;
    while (net->master0().popEvent(ev)) {}
    while (net->master1().popEvent(ev)) {}
    return 0;
}
