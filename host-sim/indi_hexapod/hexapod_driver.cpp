// indi_hexapod: an INDI telescope driver (libindi INDI::Telescope) for the hexapod mount, talking to
// the ACU over the TCS interface (docs/icd.md) on TCP (DEVICE_ADDRESS: host and port).
#include <dlfcn.h>
#include <erfa.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>

#include <connectionplugins/connectiontcp.h>
#include <indicom.h>
#include <inditelescope.h>

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// One TLM / OK STATUS line, parsed.
struct Status {
    bool valid = false;
    double utc_s = 0;
    std::string mode = "idle", track = "none";
    double act[3] = {0, 0, 0}, cmd[3] = {0, 0, 0}, skypol[2] = {0, 0}, len[6] = {0, 0, 0, 0, 0, 0};
    double track_err_arcsec = 0;
    unsigned faults = 0;
    bool on_source = false;
    unsigned corr = 0;
    bool optical = false;
};

bool field(const std::string& line, const char* key, std::string& out) {
    const std::string k = std::string(" ") + key + "=";
    std::size_t p = line.find(k);
    if (p == std::string::npos) return false;
    p += k.size();
    std::size_t e = line.find_first_of(" \r\n", p);
    out = line.substr(p, e == std::string::npos ? std::string::npos : e - p);
    return true;
}

bool numbers(const std::string& s, double* v, int n) {
    const char* p = s.c_str();
    for (int i = 0; i < n; ++i) {
        char* end = nullptr;
        v[i] = std::strtod(p, &end);
        if (end == p) return false;
        p = end;
        if (*p == ',') ++p;
    }
    return true;
}

bool parseStatus(const std::string& line, Status& s) {
    std::string v;
    Status r;
    if (!field(line, "utc", v)) return false;
    r.utc_s = std::atof(v.c_str());
    if (field(line, "mode", v)) r.mode = v;
    if (field(line, "track", v)) r.track = v;
    if (!field(line, "act", v) || !numbers(v, r.act, 3)) return false;
    if (field(line, "cmd", v)) numbers(v, r.cmd, 3);
    if (field(line, "skypol", v)) numbers(v, r.skypol, 2);
    if (field(line, "len", v)) numbers(v, r.len, 6);
    if (field(line, "track_err_arcsec", v)) r.track_err_arcsec = std::atof(v.c_str());
    if (field(line, "faults", v)) r.faults = static_cast<unsigned>(std::strtoul(v.c_str(), nullptr, 16));
    if (field(line, "onsource", v)) r.on_source = v == "1";
    if (field(line, "corr", v)) r.corr = static_cast<unsigned>(std::strtoul(v.c_str(), nullptr, 16));
    if (field(line, "corrmode", v)) r.optical = v == "optical";
    r.valid = true;
    s = r;
    return true;
}

// UTC seconds since 1970 -> ERFA two-part UTC.
void utcJd(double utc_s, double& d1, double& d2) {
    const double days = std::floor(utc_s / 86400.0);
    d1 = 2440587.5 + days;
    d2 = (utc_s - days * 86400.0) / 86400.0;
}

const char* kCorrNames[8] = {"PITCH", "THERMAL", "ROTATION", "CONE", "REFRACTION", "OT", "IT", "MODEL"};

class Hexapod : public INDI::Telescope {
public:
    Hexapod() {
        setVersion(1, 0);
        setTelescopeConnection(CONNECTION_TCP);  // before initProperties, which makes the connection plugins
    }
    const char* getDefaultName() override { return "Hexapod"; }

    bool initProperties() override {
        INDI::Telescope::initProperties();
        SetTelescopeCapability(TELESCOPE_CAN_GOTO | TELESCOPE_CAN_PARK | TELESCOPE_CAN_ABORT | TELESCOPE_HAS_TIME |
                                   TELESCOPE_HAS_LOCATION | TELESCOPE_CAN_CONTROL_TRACK,
                               0);
        if (tcpConnection) {
            tcpConnection->setDefaultHost("127.0.0.1");
            tcpConnection->setDefaultPort(7700);
        }
        IUFillNumber(&m_hor[0], "AZ", "Az (deg)", "%10.6f", 0, 360, 0, 0);
        IUFillNumber(&m_hor[1], "ALT", "El (deg)", "%10.6f", 30, 90, 0, 90);
        IUFillNumberVector(&m_horNP, m_hor, 2, getDeviceName(), "HORIZONTAL_COORD", "Horizontal", MAIN_CONTROL_TAB, IP_RW, 60, IPS_IDLE);
        IUFillSwitch(&m_polMode[0], "HEXPOL", "hexpol const", ISS_ON);
        IUFillSwitch(&m_polMode[1], "SKYPOL", "skypol const", ISS_OFF);
        IUFillSwitchVector(&m_polModeSP, m_polMode, 2, getDeviceName(), "HEXAPOD_POL_MODE", "Polarisation mode", MAIN_CONTROL_TAB, IP_RW, ISR_1OFMANY, 60, IPS_IDLE);
        IUFillNumber(&m_polValue[0], "VALUE", "Angle (deg)", "%8.3f", -180, 180, 0, 0);
        IUFillNumberVector(&m_polValueNP, m_polValue, 1, getDeviceName(), "HEXAPOD_POL_VALUE", "Polarisation", MAIN_CONTROL_TAB, IP_RW, 60, IPS_IDLE);
        IUFillNumber(&m_pol[0], "HEXPOL", "hexpol (deg)", "%10.6f", -30, 30, 0, 0);
        IUFillNumber(&m_pol[1], "SKYPOL", "skypol (deg)", "%10.6f", -180, 180, 0, 0);
        IUFillNumberVector(&m_polNP, m_pol, 2, getDeviceName(), "HEXAPOD_POL", "Polarisation now", MAIN_CONTROL_TAB, IP_RO, 60, IPS_IDLE);
        for (int i = 0; i < 6; ++i) {
            char n[16], l[32];
            std::snprintf(n, sizeof n, "L%d", i + 1);
            std::snprintf(l, sizeof l, "Jack %d (m)", i + 1);
            IUFillNumber(&m_len[i], n, l, "%9.6f", 2.7, 6.3, 0, 0);
        }
        IUFillNumberVector(&m_lenNP, m_len, 6, getDeviceName(), "HEXAPOD_JACKS", "Jack lengths", "Hexapod", IP_RO, 60, IPS_IDLE);
        IUFillText(&m_fault[0], "FAULTS", "Faults", "none");
        IUFillText(&m_fault[1], "MODE", "ACU mode", "unknown");
        IUFillTextVector(&m_faultTP, m_fault, 2, getDeviceName(), "HEXAPOD_STATUS", "ACU", "Hexapod", IP_RO, 60, IPS_IDLE);
        for (int i = 0; i < 8; ++i) IUFillSwitch(&m_corr[i], kCorrNames[i], kCorrNames[i], ISS_ON);
        IUFillSwitchVector(&m_corrSP, m_corr, 8, getDeviceName(), "HEXAPOD_CORRECTIONS", "Corrections", "Hexapod", IP_RW, ISR_NOFMANY, 60, IPS_IDLE);
        IUFillSwitch(&m_corrMode[0], "RADIO", "Radio", ISS_ON);
        IUFillSwitch(&m_corrMode[1], "OPTICAL", "Optical", ISS_OFF);
        IUFillSwitchVector(&m_corrModeSP, m_corrMode, 2, getDeviceName(), "HEXAPOD_CORR_MODE", "Correction mode", "Hexapod", IP_RW, ISR_1OFMANY, 60, IPS_IDLE);
        addDebugControl();
        setDefaultPollingPeriod(200);
        return true;
    }

    bool updateProperties() override {
        INDI::Telescope::updateProperties();
        INumberVectorProperty* nps[] = {&m_horNP, &m_polValueNP, &m_polNP, &m_lenNP};
        ISwitchVectorProperty* sps[] = {&m_polModeSP, &m_corrSP, &m_corrModeSP};
        if (isConnected()) {
            for (auto* p : nps) defineProperty(p);
            for (auto* p : sps) defineProperty(p);
            defineProperty(&m_faultTP);
        } else {
            for (auto* p : nps) deleteProperty(p->name);
            for (auto* p : sps) deleteProperty(p->name);
            deleteProperty(m_faultTP.name);
        }
        return true;
    }

    bool Handshake() override {
        PortFD = tcpConnection->getPortFD();
        m_buf.clear();
        std::string r;
        if (!command("PING", r) || r.rfind("OK PONG", 0) != 0) {
            LOGF_ERROR("The ACU did not answer PING: '%s'", r.c_str());
            return false;
        }
        if (r.find("access=status") != std::string::npos) LOG_WARN("This client is outside the ACU's allowlist: status only.");
        if (!command("SUBSCRIBE 10", r)) return false;
        return true;
    }

    bool ISNewNumber(const char* dev, const char* name, double values[], char* names[], int n) override {
        if (dev && !std::strcmp(dev, getDeviceName())) {
            if (!std::strcmp(name, m_horNP.name)) {
                IUUpdateNumber(&m_horNP, values, names, n);
                char c[128];
                std::snprintf(c, sizeof c, "PRESET %.7f %.7f %.7f", m_hor[0].value, m_hor[1].value, m_polValue[0].value);
                std::string r;
                const bool ok = command(c, r);
                m_horNP.s = ok ? IPS_BUSY : IPS_ALERT;
                if (ok) { TrackState = SCOPE_SLEWING; m_target = Target::Horizontal; m_lines_since_cmd = 0; m_taken = false; }
                IDSetNumber(&m_horNP, ok ? nullptr : "%s", r.c_str());
                return true;
            }
            if (!std::strcmp(name, m_polValueNP.name)) {
                IUUpdateNumber(&m_polValueNP, values, names, n);
                m_polValueNP.s = IPS_OK;
                IDSetNumber(&m_polValueNP, nullptr);
                return true;
            }
        }
        return INDI::Telescope::ISNewNumber(dev, name, values, names, n);
    }

    bool ISNewSwitch(const char* dev, const char* name, ISState* states, char* names[], int n) override {
        if (dev && !std::strcmp(dev, getDeviceName())) {
            if (!std::strcmp(name, m_polModeSP.name)) {
                IUUpdateSwitch(&m_polModeSP, states, names, n);
                m_polModeSP.s = IPS_OK;
                IDSetSwitch(&m_polModeSP, nullptr);
                return true;
            }
            if (!std::strcmp(name, m_corrSP.name) || !std::strcmp(name, m_corrModeSP.name)) {
                const bool mode = !std::strcmp(name, m_corrModeSP.name);
                ISwitchVectorProperty& p = mode ? m_corrModeSP : m_corrSP;
                IUUpdateSwitch(&p, states, names, n);
                bool ok = true;
                std::string r;
                if (mode) ok = command(m_corrMode[1].s == ISS_ON ? "CORR MODE OPTICAL" : "CORR MODE RADIO", r);
                else
                    for (int i = 0; i < 8 && ok; ++i)
                        ok = command((std::string("CORR ") + kCorrNames[i] + (m_corr[i].s == ISS_ON ? " ON" : " OFF")).c_str(), r);
                p.s = ok ? IPS_OK : IPS_ALERT;
                IDSetSwitch(&p, ok ? nullptr : "%s", r.c_str());
                return true;
            }
        }
        return INDI::Telescope::ISNewSwitch(dev, name, states, names, n);
    }

    bool ReadScopeStatus() override {
        if (!drain(0)) return false;
        if (!m_status.valid) return true;
        const Status& s = m_status;
        // Pointing: observed (Az, El) at the record's UTC -> apparent RA/Dec of date (ERFA: CIRS, then
        // the equation of the origins moves it to the equinox of date).
        double u1, u2;
        utcJd(s.utc_s, u1, u2);
        double ri = 0, di = 0;
        eraAtoi13("A", s.act[0] * kDeg, (90.0 - s.act[1]) * kDeg, u1, u2, m_dut1, m_lon, m_lat, m_height, 0, 0, 0, 0, 0, 0,
                  &ri, &di);
        double t1, t2, a1, a2;
        eraUtctai(u1, u2, &a1, &a2);
        eraTaitt(a1, a2, &t1, &t2);
        const double ra = eraAnp(ri - eraEo06a(t1, t2));
        m_hor[0].value = s.act[0];
        m_hor[1].value = s.act[1];
        m_pol[0].value = s.act[2];
        m_pol[1].value = s.skypol[1];
        for (int i = 0; i < 6; ++i) m_len[i].value = s.len[i];
        const bool moving = s.mode == "preset" || s.mode == "stow" || s.mode == "stop" || s.mode == "neutral";
        const bool fault = s.faults != 0;

        // States: Busy while slewing, Ok on the target, Alert on a fault (with a message, once).
        if (fault && !m_fault_seen) {
            LOGF_ERROR("ACU fault 0x%08x: the mount is held still (mode %s)", s.faults, s.mode.c_str());
            m_fault_seen = true;
        }
        if (!fault) m_fault_seen = false;
        // A status line can predate the ACU's taking of the last command (records come at 10 Hz): "not
        // moving" counts only once a line has shown the command taken, or after a second of lines.
        if (moving || s.track == "controller") m_taken = true;
        const bool settled = m_taken || ++m_lines_since_cmd > 10;
        switch (TrackState) {
            case SCOPE_SLEWING:
                if (m_target == Target::Sky && s.on_source) { TrackState = SCOPE_TRACKING; LOG_INFO("On source, tracking."); }
                else if (m_target == Target::Horizontal && s.mode == "hold" && settled) { TrackState = SCOPE_IDLE; m_horNP.s = IPS_OK; }
                else if (m_target != Target::Horizontal && !moving && s.track == "none" && settled) TrackState = SCOPE_IDLE;
                break;
            case SCOPE_PARKING:
                if (s.mode == "hold" && s.act[1] > 89.999) { SetParked(true); LOG_INFO("Parked (stowed)."); }
                break;
            default: break;
        }
        NewRaDec(ra / kDeg / 15.0, di / kDeg);
        if (fault) {
            EqNP.s = IPS_ALERT;
            IDSetNumber(&EqNP, "ACU fault 0x%08x", s.faults);
        }
        m_horNP.s = fault ? IPS_ALERT : (m_horNP.s == IPS_BUSY && s.mode == "hold" ? IPS_OK : m_horNP.s);
        IDSetNumber(&m_horNP, nullptr);
        IDSetNumber(&m_polNP, nullptr);
        IDSetNumber(&m_lenNP, nullptr);
        char f[64];
        if (fault) std::snprintf(f, sizeof f, "0x%08x", s.faults);
        else std::snprintf(f, sizeof f, "none");
        IUSaveText(&m_fault[0], f);
        IUSaveText(&m_fault[1], s.mode.c_str());
        m_faultTP.s = fault ? IPS_ALERT : IPS_OK;
        IDSetText(&m_faultTP, fault ? "ACU fault %s" : nullptr, f);
        return true;
    }

    bool Goto(double ra_h, double dec_deg) override {
        // Apparent RA/Dec of date -> CIRS (+ equation of the origins) -> ICRS, as the ICD wants.
        const double now = static_cast<double>(std::time(nullptr));
        double u1, u2, a1, a2, t1, t2;
        utcJd(now, u1, u2);
        eraUtctai(u1, u2, &a1, &a2);
        eraTaitt(a1, a2, &t1, &t2);
        const double ri = eraAnp(ra_h * 15.0 * kDeg + eraEo06a(t1, t2));
        double rc = 0, dc = 0, eo = 0;
        eraAtic13(ri, dec_deg * kDeg, t1, t2, &rc, &dc, &eo);
        char c[160];
        std::snprintf(c, sizeof c, "TRACK RADEC %.9f %.8f %s %.6f", eraAnp(rc) / kDeg / 15.0, dc / kDeg,
                      m_polMode[1].s == ISS_ON ? "SKYPOL" : "HEXPOL", m_polValue[0].value);
        std::string r;
        if (!command(c, r)) {
            LOGF_ERROR("Goto refused: %s", r.c_str());
            return false;
        }
        m_target = Target::Sky;
        m_lines_since_cmd = 0;
        m_taken = false;
        m_goto_ra = ra_h;
        m_goto_dec = dec_deg;
        TrackState = SCOPE_SLEWING;
        LOGF_INFO("Slewing to RA %.6f h Dec %.6f deg (%s)", ra_h, dec_deg, r.c_str());
        return true;
    }

    bool Abort() override {
        std::string r;
        const bool ok = command("STOP", r);
        if (ok) { TrackState = SCOPE_IDLE; m_target = Target::None; }
        return ok;
    }
    bool Park() override {
        std::string r;
        if (!command("STOW", r)) { LOGF_ERROR("Park refused: %s", r.c_str()); return false; }
        TrackState = SCOPE_PARKING;
        m_target = Target::None;
        LOG_INFO("Parking (stow).");
        return true;
    }
    bool UnPark() override {
        std::string r;
        if (!command("NEUTRAL", r)) { LOGF_ERROR("Unpark refused: %s", r.c_str()); return false; }
        SetParked(false);
        return true;
    }
    bool SetTrackEnabled(bool enabled) override {
        if (!enabled) return Abort();
        if (m_target != Target::Sky) { LOG_WARN("Tracking needs a target: use EQUATORIAL_EOD_COORD."); return false; }
        return Goto(m_goto_ra, m_goto_dec);
    }
    bool updateTime(ln_date*, double) override { return true; }  // the ACU keeps UTC itself
    bool updateLocation(double lat, double lon, double elev) override {
        if (lon > 180) lon -= 360;
        char c[128];
        std::snprintf(c, sizeof c, "SITE %.7f %.7f %.1f", lat, lon, elev);
        std::string r;
        if (!command(c, r)) { LOGF_ERROR("Location refused: %s", r.c_str()); return false; }
        m_lat = lat * kDeg;
        m_lon = lon * kDeg;
        m_height = elev;
        return true;
    }

private:
    enum class Target { None, Sky, Horizontal };

    // Reads what is there (waiting up to wait_ms for the first byte) and handles complete lines.
    bool drain(int wait_ms) {
        if (PortFD < 0) return false;
        pollfd p{PortFD, POLLIN, 0};
        if (::poll(&p, 1, wait_ms) <= 0) return true;
        char b[4096];
        const ssize_t n = ::recv(PortFD, b, sizeof b, MSG_DONTWAIT);
        if (n == 0) { LOG_ERROR("The ACU closed the connection."); return false; }
        if (n > 0) m_buf.append(b, static_cast<std::size_t>(n));
        std::size_t e;
        while ((e = m_buf.find('\n')) != std::string::npos) {
            std::string line = m_buf.substr(0, e);
            m_buf.erase(0, e + 1);
            if (!line.empty() && line.back() == '\r') line.pop_back();
            if (line.rfind("TLM ", 0) == 0) parseStatus(line, m_status);
            else m_replies.push_back(line);
        }
        return true;
    }

    // Sends one command line and waits (up to 3 s) for its one reply; true for "OK ...".
    bool command(const char* text, std::string& reply) {
        reply.clear();
        if (PortFD < 0) { reply = "not connected"; return false; }
        LOGF_DEBUG("-> %s", text);
        m_replies.clear();
        std::string line = std::string(text) + "\n";
        if (::send(PortFD, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
            reply = "send failed";
            return false;
        }
        for (int k = 0; k < 60 && m_replies.empty(); ++k)
            if (!drain(50)) break;
        if (m_replies.empty()) { reply = "no reply from the ACU"; return false; }
        reply = m_replies.front();
        LOGF_DEBUG("<- %s", reply.c_str());
        return reply.rfind("OK", 0) == 0;
    }

    std::string m_buf;
    std::vector<std::string> m_replies;
    Status m_status;
    Target m_target = Target::None;
    bool m_taken = false;          // a status line since the last slew command showed it taken
    int m_lines_since_cmd = 0;
    double m_goto_ra = 0, m_goto_dec = 0;
    bool m_fault_seen = false;
    double m_lat = 19.536 * kDeg, m_lon = -155.576 * kDeg, m_height = 3396.0, m_dut1 = 0.0;

    INumber m_hor[2], m_polValue[1], m_pol[2], m_len[6];
    INumberVectorProperty m_horNP, m_polValueNP, m_polNP, m_lenNP;
    ISwitch m_polMode[2], m_corr[8], m_corrMode[2];
    ISwitchVectorProperty m_polModeSP, m_corrSP, m_corrModeSP;
    IText m_fault[2] = {};
    ITextVectorProperty m_faultTP;
};

std::unique_ptr<Hexapod> g_hexapod(new Hexapod());

}  // namespace

// libindidriver.so provides the driver's main (its event loop). This one only forwards to it, so that
// no other `main` in a static library on the link line can take its place.
extern "C" int main(int argc, char** argv) {
    using MainFn = int (*)(int, char**);
    auto next = reinterpret_cast<MainFn>(dlsym(RTLD_NEXT, "main"));
    if (!next) {
        std::fprintf(stderr, "indi_hexapod: libindidriver's main not found: %s\n", dlerror());
        return 1;
    }
    return next(argc, argv);
}

