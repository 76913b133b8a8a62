// The target binary: `hexacu --bus CAN0,CAN1 [--config FILE] [--sequence preset:AZ:EL:HP,stow]
// [--duration S] [--listen ADDR:PORT|off] [--allow CIDR,...] [--log-dir DIR [--log-max-bytes N]
// [--log-files N]] [--iers FILE]`, serving the TCS on 127.0.0.1:7700 unless
// told otherwise. Its board: two SocketCAN buses and the POSIX clock handed to fw::AcuProgram (the
// CANopen network, the controller, the TCS interface, the lifecycle on absolute 5 ms deadlines with the
// allocation trap armed; docs/architecture.md). It links the loop libraries only: the same loop against
// simulated nodes is `hexsim rt-check` (docs/performance.md).
// Exit: 0 done, 2 bad usage / no bus / cannot listen, 3 node lost (heartbeat), 4 boot failed.
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "firmware/acu_program.hpp"
#include "firmware/iers_file.hpp"
#include "hal/text_file.hpp"
#include "textio/text_check.hpp"
#include "hal/posix_clock.hpp"
#include "hal/socketcan.hpp"

namespace {

const char* const kUsage =
    "usage: hexacu --bus CAN0,CAN1 [--config FILE] [--sequence preset:AZ:EL:HP,stow] [--duration S]\n"
    "              [--listen ADDR:PORT|off (default 127.0.0.1:7700)] [--allow CIDR,...]\n"
    "              [--log-dir DIR] [--log-max-bytes N (bytes per file, default 16777216)] [--log-files N (default 4)]\n"
    "              [--iers FILE (IERS finals2000A: DUT1 and polar motion; none: DUT1 0, a warning)]\n"
    "Logs, IERS and clock steps: docs/time.md.\n"
    "The same loop against simulated nodes: hexsim rt-check (hexsim rt-check --help).\n";

// Bad input: one line on stderr, exit 2 (-h / --help prints kUsage on stdout, exit 0).
int usage(const char* fmt, const char* what = "") {
    std::fprintf(stderr, "hexacu: ");
    std::fprintf(stderr, fmt, what);
    std::fprintf(stderr, " (usage: hexacu --help)\n");
    return 2;
}

// The configuration file (`sequence SPEC`, `duration S`, each at most once, '#' comments) through the
// bounded reader: a regular file of at most 16 KiB, no NUL byte, lines under 256 bytes; errors name
// FILE:LINE. Read once, before the loop starts.
constexpr std::size_t kConfigMaxBytes = 16384;
constexpr std::size_t kConfigMaxLine = 255;
char g_config_text[kConfigMaxBytes];

struct Args {
    const char* bus = nullptr;
    const char* config = nullptr;
    const char* iers = nullptr;
    fw::AcuProgramOptions opt;
};

// A whole positive number of at most max: false otherwise.
bool parseCount(const char* v, unsigned long long max, unsigned long long& out) {
    char* end = nullptr;
    if (!*v || *v == '-' || *v == '+') return false;
    out = std::strtoull(v, &end, 10);
    return *end == '\0' && out >= 1 && out <= max;
}

// Options; 0 or the exit code of a bad one (after its message).
int parseArgs(int argc, char** argv, Args& a) {
    for (int i = 1; i < argc; ++i) {
        const char* o = argv[i];
        if (!std::strcmp(o, "-h") || !std::strcmp(o, "--help")) {
            std::fputs(kUsage, stdout);
            return -1;
        }
        bool known = false;
        for (const char* k : {"--bus", "--config", "--sequence", "--listen", "--allow", "--duration", "--rt-check", "--start",
                              "--log-dir", "--log-max-bytes", "--log-files", "--iers"})
            known = known || !std::strcmp(o, k);
        if (!known) return usage("unknown option '%s'", o);
        if (i + 1 >= argc) return usage("option needs a value: %s", o);
        const char* v = argv[++i];
        if (!std::strcmp(o, "--bus")) a.bus = v;
        else if (!std::strcmp(o, "--config")) a.config = v;
        else if (!std::strcmp(o, "--sequence")) {
            if (!a.opt.sequence.parse(v)) return usage("bad --sequence '%s'", v);
        } else if (!std::strcmp(o, "--listen") || !std::strcmp(o, "--allow")) {
            const char*& dst = o[2] == 'l' ? a.opt.listen : a.opt.allow;
            if (dst) return usage("repeated option '%s'", o);
            dst = v;
        } else if (!std::strcmp(o, "--duration")) {
            char* end = nullptr;
            a.opt.duration_s = std::strtod(v, &end);
            if (*end || !(a.opt.duration_s > 0)) return usage("--duration is not a positive number: '%s'", v);
        } else if (!std::strcmp(o, "--log-dir")) a.opt.log.dir = v;
        else if (!std::strcmp(o, "--iers")) a.iers = v;
        else if (!std::strcmp(o, "--log-max-bytes") || !std::strcmp(o, "--log-files")) {
            unsigned long long n = 0;
            if (!parseCount(v, 1ull << 40, n)) return usage("%s is not a whole positive number", o);
            if (o[6] == 'm') a.opt.log.max_bytes = n;
            else a.opt.log.files = n > 1000 ? 1000 : static_cast<int>(n);
        } else if (!std::strcmp(o, "--rt-check") || !std::strcmp(o, "--start")) {
            return usage("%s runs on simulated nodes: it is `hexsim rt-check` now", o);
        }
    }
    if (!a.bus) return usage("--bus CAN0,CAN1 is required%s");
    return 0;
}

// One error of the config file: "config FILE:LINE: reason", exit 2.
int configError(const char* file, int line, const char* reason) {
    char msg[400];
    std::snprintf(msg, sizeof msg, "config %s:%d: %s", file, line, reason);
    return usage("%s", msg);
}

// The config file: `sequence LIST` and `duration S` lines, each at most once, # comments.
int readConfig(Args& a) {
    hal::RegularFile f;
    char why[hal::kFileReasonBytes] = {};
    if (!f.open(a.config, kConfigMaxBytes, why) || !f.readAll(g_config_text, why)) {
        char msg[400];
        std::snprintf(msg, sizeof msg, "config '%s': %s", a.config, why);
        return usage("%s", msg);
    }
    const std::size_t size = f.size();
    f.close();
    textio::TextError te;
    if (!textio::checkText(g_config_text, size, kConfigMaxBytes, kConfigMaxLine, te))
        return configError(a.config, te.line, te.reason);
    textio::LineCursor cur(g_config_text, size);
    const char* text = nullptr;
    std::size_t n = 0;
    int seen_sequence = 0, seen_duration = 0;
    char reason[300];
    while (cur.next(text, n)) {
        char line[kConfigMaxLine + 1];
        std::memcpy(line, text, n);
        line[n] = '\0';
        if (char* hash = std::strchr(line, '#')) *hash = '\0';
        char key[64], val[192], extra[8];
        const int k = std::sscanf(line, "%63s %191s %7s", key, val, extra);
        if (k <= 0) continue;  // blank or comment
        if (k != 2) return configError(a.config, cur.line(), "expected KEY VALUE");
        int* seen = !std::strcmp(key, "sequence") ? &seen_sequence : !std::strcmp(key, "duration") ? &seen_duration : nullptr;
        if (!seen) {
            std::snprintf(reason, sizeof reason, "unknown config key '%s'", key);
            return configError(a.config, cur.line(), reason);
        }
        if (*seen) {
            std::snprintf(reason, sizeof reason, "duplicate key '%s' (first on line %d)", key, *seen);
            return configError(a.config, cur.line(), reason);
        }
        *seen = cur.line();
        if (seen == &seen_sequence) {
            if (!a.opt.sequence.parse(val)) {
                std::snprintf(reason, sizeof reason, "bad sequence '%s'", val);
                return configError(a.config, cur.line(), reason);
            }
        } else {
            char* end = nullptr;
            a.opt.duration_s = std::strtod(val, &end);
            if (*end || !(a.opt.duration_s > 0)) {
                std::snprintf(reason, sizeof reason, "duration is not a positive number: '%s'", val);
                return configError(a.config, cur.line(), reason);
            }
        }
    }
    return 0;
}

// On a bus the ACU serves its TCS by default (docs/icd.md); "off" serves nothing.
int resolveListen(fw::AcuProgramOptions& o) {
    if (o.listen && !std::strcmp(o.listen, "off")) o.listen = nullptr;
    else if (!o.listen) o.listen = "127.0.0.1:7700";
    if (o.allow && !o.listen) return usage("--allow is for the TCS interface: give --listen ADDR:PORT too%s");
    return 0;
}

int openBuses(const char* bus, hal::SocketCan& can0, hal::SocketCan& can1) {
    char names[64];
    std::snprintf(names, sizeof names, "%s", bus);
    char* comma = std::strchr(names, ',');
    if (!comma) return usage("--bus needs two interfaces, CAN0,CAN1: '%s'", bus);
    *comma = '\0';
    if (can0.open(names) != hal::Status::Ok) return usage("%s", can0.errorText());
    if (can1.open(comma + 1) != hal::Status::Ok) return usage("%s", can1.errorText());
    return 0;
}

// The IERS file, read before the loop starts (a bad one: exit 2, naming FILE:LINE; a missing one: a
// warning, DUT1 0 until it appears), then re-read by the log thread when it changes.
fw::IersFile g_iers;
int readIers(const char* path) {
    g_iers.setPath(path);
    char msg[fw::EopTable::kErrorBytes];
    switch (g_iers.poll(msg)) {
        case fw::IersFile::Poll::Failed: return usage("IERS file %s", msg);
        case fw::IersFile::Poll::Missing:
            std::fprintf(stderr, "hexacu: warning: IERS file %s (DUT1 0, no polar motion until it appears)\n", msg);
            return 0;
        case fw::IersFile::Poll::Loaded: std::printf("hexacu: IERS file %s\n", msg); return 0;
        case fw::IersFile::Poll::Unchanged: return 0;
    }
    return 0;
}

hal::PosixClock g_clock;
hal::MonotonicCpuTimer g_cpu;
hal::SocketCan g_can0, g_can1;
fw::AcuProgram g_acu(g_can0, g_can1, g_clock, g_cpu);

}  // namespace

int main(int argc, char** argv) {
    Args a;
    int rc = parseArgs(argc, argv, a);
    if (rc < 0) return 0;  // --help
    if (rc == 0 && a.config) rc = readConfig(a);
    if (rc == 0) rc = resolveListen(a.opt);
    if (rc == 0 && !a.opt.log.dir && (a.opt.log.max_bytes != fw::LogSettings().max_bytes || a.opt.log.files != fw::LogSettings().files))
        rc = usage("--log-max-bytes and --log-files are for the log files: give --log-dir DIR too%s");
    if (rc == 0 && a.iers) rc = readIers(a.iers);
    if (rc != 0) return rc;
    char why[256];
    if (!g_acu.openLogs(a.opt.log, why, sizeof why)) return usage("%s", why);
    if (a.iers) g_acu.setIers(&g_iers);
    // The port is bound before any bus is opened: clients wait in the backlog until the loop runs.
    if (a.opt.listen && !g_acu.listen(a.opt.listen, a.opt.allow, why, sizeof why)) return usage("%s", why);
    rc = openBuses(a.bus, g_can0, g_can1);
    if (rc != 0) return rc;
    if (!a.iers) std::fprintf(stderr, "hexacu: warning: no IERS file (--iers): DUT1 0 unless set over the TCS, no polar motion\n");
    return g_acu.run(a.opt);
}
