// libFuzzer target for every CAN decoder: CANopen frames, PDOs, the candump log parser, and the master's
// dispatch with the CiA 402 / 406 / 401 drivers and the sensor adapter behind it (not part of the unit-test build: .cc).
//   clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -I. -isystem /usr/include/eigen3 \
//     tests/fuzz/fuzz_can_decoders.cc firmware/canopen/*.cpp host-sim/sim/sim_can_bus.cpp hal/can_log.cpp \
//     firmware/scheduler.cpp -o build/fuzz_can_decoders && build/fuzz_can_decoders -runs=200000
// Input: a sequence of 10-byte records (id lo, id hi, dlc, 8 data bytes -> frames) or, for the log parser,
// the raw text. Invariants: no crash or sanitizer report; decoders never accept DLC > 8.
#include <cstdint>
#include <cstdlib>
#include "firmware/canopen/mount_network.hpp"
#include "hal/can_log.hpp"
#include "host-sim/sim/sim_can_bus.hpp"

namespace {
struct ZeroClock final : hal::Clock {
    std::int64_t t = 0;
    std::int64_t monotonicNs() const override { return t; }
    std::int64_t utcNs() const override { return t; }
    hal::Status waitUntil(std::int64_t d) override { t = d; return hal::Status::Ok; }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    hal::CanLogEntry e;
    if (hal::parseCanLogLine(reinterpret_cast<const char*>(data), size, e) && e.frame.dlc > 8) std::abort();
    static ZeroClock clock;
    static sim::SimCanNetwork n0("can0", clock), n1("can1", clock);
    static sim::SimCanBus* m0 = n0.attach();
    static sim::SimCanBus* m1 = n1.attach();
    static sim::SimCanBus* j0 = n0.attach();
    static sim::SimCanBus* j1 = n1.attach();
    static fw::canopen::MountNetwork net(*m0, *m1);
    static bool booted = false;
    if (!booted) { net.startBoot(0); booted = true; }
    for (std::size_t i = 0; i + 11 <= size; i += 11) {
        hal::CanFrame f;
        f.id = (static_cast<std::uint32_t>(data[i]) | (static_cast<std::uint32_t>(data[i + 1]) << 8)) & 0x7FF;
        f.dlc = static_cast<std::uint8_t>(data[i + 2] % 9);
        for (int k = 0; k < 8; ++k) f.data[static_cast<std::size_t>(k)] = data[i + 3 + static_cast<std::size_t>(k)];
        fw::canopen::SdoMessage m;
        std::uint8_t node;
        fw::canopen::decodeSdo(f, true, node, m);
        fw::canopen::decodeSdo(f, false, node, m);
        fw::canopen::DriveTpdo t;
        fw::canopen::decodeDriveTpdo(f, t);
        hal::LimitSnapshot s;
        fw::canopen::decodeIoTpdo(f, s);
        double si = 0;
        const int ch = static_cast<int>(data[i + 3] % 32);  // 0 and 29-31: out of range
        fw::canopen::sensorFromWire(ch, static_cast<std::int16_t>(f.data[1] | (f.data[2] << 8)), si);
        fw::canopen::sensorTpdoIndex(0x21, f.id);
        ((data[i + 2] & 0x80) ? j1 : j0)->send(f);
        clock.t += 1'000'000;
        net.poll(clock.t);
        net.cycle(clock.t);
        hal::CanRxFrame rx;
        while (j0->receive(rx)) {}
        while (j1->receive(rx)) {}
    }
    hal::TemperatureSnapshot ts;
    net.sensors().read(ts);  // the sensor adapter behind the dispatch (TPDOs 0x1A1.., 0x221..)
    hal::WeatherReading wr;
    net.sensors().read(wr);
    fw::canopen::Event ev;
    while (net.master0().popEvent(ev)) {}
    while (net.master1().popEvent(ev)) {}
    return 0;
}
