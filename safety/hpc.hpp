// safety::Hpc: the hexapod computer's safety level, a second, independent stop of the mount (docs/safety.md,
// "Two levels"). It listens to both CAN buses (aux encoders, limit switches, the drives' and the ACU's
// PDOs, the ACU's heartbeat and SYNC), computes the pose by its own FK every cycle, checks the hard
// envelope and, on a trip, drops the Safe Torque Off output of the I/O node and NMT-stops the drives;
// latched until an explicit reset. It never steers. Pure logic on hal::CanFrame: no clock, no heap.
#pragma once
#include <array>
#include <cstdint>
#include "hal/can.hpp"
#include "hal/encoder.hpp"
#include "kinematics/fk.hpp"
#include "kinematics/ik.hpp"

namespace safety {

// The bus plan the HPC reads and writes (docs/can.md). It decodes its frames itself: it shares no
// CANopen code with the ACU.
namespace hpc_bus {
constexpr int kBusDrives = 0;  // can0: drives
constexpr int kBusSafety = 1;  // can1: aux encoders, I/O node, sensor node
constexpr std::uint8_t kHpcNode = 0x30, kAcuNode = 0x7F, kIoNode = 0x20;
constexpr std::uint8_t kDriveNode0 = 0x01, kAuxNode0 = 0x11;  // jack i: node + i
constexpr std::uint32_t kCobNmt = 0x000, kCobSync = 0x080;
constexpr std::uint32_t kCobHeartbeat = 0x700 + kHpcNode;  // 0x730, DLC 1, every 50 ms
constexpr std::uint32_t kCobState = 0x180 + kHpcNode;      // 0x1B0, DLC 8, every cycle (HpcStatePdo)
constexpr std::uint32_t kCobReset = 0x200 + kHpcNode;      // 0x230, DLC 3, ACU -> HPC: reset request
constexpr std::uint32_t kCobSto = 0x200 + kIoNode;         // 0x220, DLC 1, HPC -> I/O node 0x6200:01
constexpr std::uint8_t kStoRelease = 0x01;  // bit 0 of 0x6200:01: 1 = torque permitted, 0 = Safe Torque Off
constexpr std::uint8_t kResetKey0 = 0x5A, kResetKey1 = 0xA5;  // reset request bytes 0-1; byte 2 bit 0: limit override
constexpr std::uint8_t kNmtStop = 0x02;
}  // namespace hpc_bus

enum class HpcState : std::uint8_t {
    Waiting = 0,   // not every input heard yet (power-up, ACU booting): STO low, nothing latched
    Clear = 1,     // every input fresh, envelope clear: STO released
    Tripped = 2,   // latched: STO low, drives NMT-stopped, until an accepted reset
    Recovery = 3   // reset with the limit override while outside the envelope: STO released, the
                   // excess present at the reset may shrink, never grow
};
const char* hpcStateName(HpcState s);

enum class HpcCause : std::uint8_t {
    None = 0,
    AcuHeartbeat,   // the ACU's heartbeat (0x77F) older than its timeout
    AcuSync,        // the ACU's SYNC missing on a bus (it stopped cycling)
    AcuPdo,         // the ACU's drive RPDOs missing (its loop stopped, its heartbeat may run)
    AuxStale,       // an aux encoder's TPDO missing or malformed
    IoStale,        // the I/O node's TPDO missing or malformed
    DriveStale,     // a drive's TPDO (main encoder) missing
    EStop,          // e-stop loop open
    LimitSwitch,    // a u-joint or jack end switch open
    LegLength,      // an aux leg outside 2.8-6.2 m (+ tolerance)
    UJoint,         // a u-joint angle above 52 deg (+ tolerance)
    Elevation,      // El below 30 deg (- tolerance)
    Hexpol,         // |hexpol| above 30 deg (+ tolerance)
    JackSpeed,      // an aux-measured jack speed above the runaway threshold
    PlatformSpeed,  // the platform's rotation rate above the mount's
    Lateral,        // the rotation point moved across the pointing axis: legs not moving as a mount
    CommandSpeed,   // the ACU commands a jack speed above the drive limit
    MainAux,        // a drive's main encoder and its aux encoder disagree
    StopEnvelope,   // the stop from the measured speeds would end further beyond a hard limit
    AuxFk,          // no physical pose for the aux lengths
    Count
};
constexpr int kHpcCauseCount = static_cast<int>(HpcCause::Count);
static_assert(kHpcCauseCount <= 32, "causes are kept in a 32-bit mask");
constexpr std::uint32_t hpcCauseBit(HpcCause c) { return 1u << static_cast<unsigned>(c); }
const char* hpcCauseName(HpcCause c);
// Position causes: present while the mount is outside; a reset with the limit override recovers them.
bool hpcCauseIsPosition(HpcCause c);

// Thresholds and timeouts (SI units: m, rad, s; documented in docs/safety.md, "The HPC's checks").
struct HpcLimits {
    double cycle_s = 0.005;                 // the HPC's own cycle
    double leg_min_m = 2.8, leg_max_m = 6.2;
    double leg_tolerance_m = 0.0005;        // as the ACU's: stow rests on 2.8 m
    double el_min_rad = 30.0 * kin::kDeg;
    double hexpol_max_rad = 30.0 * kin::kDeg;
    double ujoint_max_rad = 52.0 * kin::kDeg;
    double angle_tolerance_rad = 5.0 * kin::kArcsec;
    double jack_speed_max_mps = 0.025;      // 125 % of the drive's 20 mm/s
    int speed_window = 4;                   // cycles the speeds are differenced over (20 ms)
    double platform_speed_max_rad_s = 1.5 * kin::kDeg;  // the mount slews at up to 0.67 deg/s
    double lateral_max_m = 0.010;           // rotation point across the pointing axis
    double command_speed_max_mps = 0.021;   // 105 % of the drive limit (the ACU saturates at 20 mm/s)
    double main_aux_max_m = 0.002;          // twice the ACU's own 1 mm
    // Stop by STO: reaction (this cycle + the STO time) then the brake's deceleration (conservative).
    double stop_reaction_s = 0.025;
    double stop_decel_mps2 = 0.25;
    // Freshness (s).
    double aux_max_age_s = 0.020;           // 4 SYNC periods
    double io_max_age_s = 0.020;
    double drive_max_age_s = 0.020;
    double sync_max_age_s = 0.020;
    double rpdo_max_age_s = 0.020;
    double acu_heartbeat_timeout_s = 0.125; // 2.5 x 50 ms, as the drives' consumer
    double heartbeat_period_s = 0.050;      // the HPC's own heartbeat
    double nmt_repeat_s = 0.050;            // NMT Stop repeated while a drive still sends PDOs,
    double nmt_window_s = 1.0;              // for this long after the trip; then STO alone holds the
                                            // drives, so a restarted ACU can boot them (no torque) and
                                            // relay the RESET that clears the trip
    // Recovery: the excess present at the reset may grow by at most this.
    double recovery_slack_m = 0.0001;
    double recovery_slack_rad = 1.0 * kin::kArcsec;
};

// The scales of the encoders as built, per jack (metres per count, the calibration's offset: the
// same calibration as the ACU's, docs/configuration.md); the main scale also gives the commanded
// velocity (counts/s).
struct HpcScales {
    std::array<hal::EncoderScale, kin::kJackCount> aux, main;
    HpcScales() {
        aux.fill(hal::auxEncoderScale());
        main.fill(hal::mainEncoderScale());
    }
};

// The node ids the HPC hears and writes: the configuration's drive_nodes, encoder_nodes and io_node
// (docs/configuration.md); the default is the bus plan above. Each 1..127, distinct on their bus (the
// configuration's parser checks both). Jack i's drive TPDO is 0x180 + drive[i], the ACU's RPDO to it
// 0x200 + drive[i]; its aux encoder's TPDO 0x180 + aux[i]; the I/O node's TPDO 0x180 + io, the STO
// output 0x200 + io.
struct HpcNodes {
    std::array<std::uint8_t, kin::kJackCount> drive{}, aux{};
    std::uint8_t io = hpc_bus::kIoNode;
    HpcNodes() {
        for (std::size_t i = 0; i < kin::kJackCount; ++i) {
            drive[i] = static_cast<std::uint8_t>(hpc_bus::kDriveNode0 + i);
            aux[i] = static_cast<std::uint8_t>(hpc_bus::kAuxNode0 + i);
        }
    }
};

// The state PDO (0x1B0, DLC 8), encoded and decoded here (the ACU decodes it with decodeHpcState).
struct HpcStatePdo {
    HpcState state = HpcState::Waiting;
    HpcCause first_cause = HpcCause::None;
    std::int8_t index = -1;        // jack (0-5), switch (0-23) or bus (0-1) of the first cause; -1 none
    bool sto_released = false;     // what the STO output says
    bool resettable = false;       // no cause present: a reset would be accepted (Tripped)
    bool acu_seen = false;         // the ACU's heartbeat is fresh
    bool reset_refused = false;    // the last reset request was refused
    double el_rad = 0.0;           // the HPC's El (0.01 deg on the wire); NaN without a pose
    std::uint16_t counter = 0;     // cycles, wraps
    // The envelope is clear: the ACU may enable the drives.
    bool envelopeClear() const { return state == HpcState::Clear || state == HpcState::Recovery; }
};
hal::CanFrame encodeHpcState(const HpcStatePdo& s);
bool decodeHpcState(const hal::CanFrame& f, HpcStatePdo& s);
hal::CanFrame hpcResetRequest(bool limit_override);

class Hpc {
public:
    struct TxFrame {
        int bus = 0;
        hal::CanFrame frame;
    };
    static constexpr int kMaxTx = 8;
    struct Output {
        std::array<TxFrame, kMaxTx> tx{};  // to send this cycle, in order
        int tx_count = 0;
        bool sto_released = false;
        bool nmt_stop_sent = false;  // this cycle
        HpcStatePdo pdo;
    };
    // One latched cause: when (the HPC's clock), which, the index, the value seen and its limit.
    struct Trip {
        std::int64_t time_ns = 0;
        HpcCause cause = HpcCause::None;
        std::int8_t index = -1;
        double value = 0.0, limit = 0.0;
    };

    explicit Hpc(const kin::Geometry& g, const HpcLimits& lim = HpcLimits(), const HpcScales& sc = HpcScales(),
                 const HpcNodes& nodes = HpcNodes());

    // A received frame of bus 0 (can0) or 1 (can1), at the HPC's clock. Never allocates.
    void onFrame(int bus, const hal::CanFrame& f, std::int64_t now_ns);
    // One cycle at now_ns: checks, state machine, the frames to send. The reference stays valid until
    // the next call.
    const Output& cycle(std::int64_t now_ns);

    HpcState state() const { return m_state; }
    std::uint32_t latched() const { return m_latched; }
    std::uint32_t present() const { return m_present; }  // every cause seen in the last cycle
    const Trip& firstTrip() const { return m_first; }
    int tripCount() const { return m_trip_count; }
    bool lastResetRefused() const { return m_reset_refused; }
    bool hasPose() const { return m_have_pose; }
    const kin::MountAngles& angles() const { return m_angles; }
    double ujointMax() const { return m_uj_max; }
    double lateralM() const { return m_lateral_m; }
    double platformSpeedRadS() const { return m_platform_speed; }
    double jackSpeedMaxMps() const { return m_jack_speed_max; }
    const HpcLimits& limits() const { return m_lim; }
    const HpcScales& scales() const { return m_sc; }
    const HpcNodes& nodes() const { return m_nodes; }

private:
    struct Excess {
        double leg = 0, el = 0, hexpol = 0, ujoint = 0;
    };
    void raise(HpcCause c, int index, double value, double limit);
    bool checkLinks(std::int64_t now_ns);
    static std::uint32_t positionMask();
    bool readAux(std::int64_t now_ns);
    bool solvePose();
    void checkPose();
    void checkSpeeds(std::int64_t now_ns);
    void checkMainAux();
    void checkCommands();
    void checkSwitches();
    void checkStop();
    Excess excessOf(const kin::Lengths& L, const kin::MountAngles& m, double uj) const;
    void handleReset();
    void updateState(bool inputs_fresh);
    void emit(std::int64_t now_ns);
    void push(int bus, const hal::CanFrame& f);

    kin::Geometry m_g;
    HpcLimits m_lim;
    HpcScales m_sc;
    HpcNodes m_nodes;
    kin::ForwardKinematics m_fk;
    Output m_out;
    HpcState m_state = HpcState::Waiting;
    std::uint32_t m_present = 0, m_latched = 0;
    Trip m_first;
    int m_trip_count = 0;
    std::int64_t m_now = 0;
    std::uint16_t m_counter = 0;
    // What the frames said, with the time they arrived (-1: never).
    std::array<std::uint32_t, kin::kJackCount> m_aux_counts{};
    std::array<std::int64_t, kin::kJackCount> m_aux_t{};
    std::array<bool, kin::kJackCount> m_aux_bad{};  // the last frame was malformed
    std::array<std::int32_t, kin::kJackCount> m_main_counts{};
    std::array<std::int64_t, kin::kJackCount> m_main_t{};
    std::array<std::int32_t, kin::kJackCount> m_cmd_counts{};
    std::array<std::int64_t, kin::kJackCount> m_cmd_t{};
    std::array<std::uint8_t, 4> m_io{};
    std::int64_t m_io_t = -1;
    bool m_io_bad = false;
    std::int64_t m_acu_hb_t = -1;
    std::array<std::int64_t, 2> m_sync_t{};
    bool m_reset_pending = false, m_reset_override = false, m_reset_refused = false;
    // The pose of the aux lengths (own FK, warm from the last cycle).
    bool m_have_pose = false;
    kin::Lengths m_L{};
    kin::Pose m_pose;
    kin::LegSet m_legs;
    kin::FkWarm m_warm;
    kin::MountAngles m_angles;
    double m_uj_max = 0.0, m_lateral_m = 0.0, m_platform_speed = 0.0, m_jack_speed_max = 0.0;
    kin::Lengths m_speed{};  // m/s, per jack, over the window
    // History for the speeds (ring of the last cycles' lengths, rotations and times).
    static constexpr int kRing = 16;
    std::array<kin::Lengths, kRing> m_hist_L{};
    std::array<kin::Mat3, kRing> m_hist_R{};
    std::array<std::int64_t, kRing> m_hist_t{};
    int m_hist_n = 0, m_hist_head = 0;
    // Recovery: the excess and the switches open at the accepted reset.
    Excess m_rec{};
    std::array<std::uint8_t, 4> m_rec_io{};
    std::uint32_t m_rec_exempt = 0;  // the position causes present at the reset
    std::int64_t m_hb_next = 0, m_nmt_next = 0;
    bool m_nmt_due = false;
    int m_nmt_sends = 0;  // NMT Stops sent since the trip
    std::int64_t m_nmt_last = -1;  // when the last one went out
    std::int64_t m_nmt_first = -1;  // when the first one went out (the trip)
};

}  // namespace safety
