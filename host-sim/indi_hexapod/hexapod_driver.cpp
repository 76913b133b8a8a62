// indi_hexapod: an INDI telescope driver (libindi INDI::Telescope) for the hexapod mount, talking to
// the ACU over the TCS interface (docs/icd.md) on TCP (DEVICE_ADDRESS: host and port). It states only
// what the ACU reports: every shown state comes from the ACU's replies, its INFO and its status lines.
#include <arpa/inet.h>
#include <erfa.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include <connectionplugins/connectiontcp.h>
#include <indicom.h>
#include <indiguiderinterface.h>
#include <inditelescope.h>

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kArcsec = kDeg / 3600.0;
constexpr double kSiderealArcsecPerS = 15.041067;  // the sky's rate at the equator
constexpr double kLinkSilenceS = 1.0;               // no status line for this long: the link is lost
// Manual motion (TELESCOPE_SLEW_RATE: Guide, Centering, Find, Max), arcsec/s on the sky.
constexpr double kSlewRates[4] = {15.0, 60.0, 300.0, 1200.0};

double monoS() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// One TLM / OK STATUS line, parsed.
struct Status {
    bool valid = false;
    double utc_s = 0;
    unsigned long tick = 0;
    std::string mode = "idle", track = "none";
    double act[3] = {0, 0, 0}, skypol[2] = {0, 0}, len[6] = {0, 0, 0, 0, 0, 0};
    unsigned faults = 0;
    bool on_source = false;
    unsigned corr = 0;
    bool optical = false;
    std::string hpc = "none";  // the HPC's state and first cause, "clear" or "tripped AcuSync" (docs/safety.md)
};

// The ACU's INFO reply: site, DUT1, sync and offsets, stow state.
struct Info {
    bool valid = false;
    double lat = 0, lon = 0, height = 0, dut1 = 0;
    double sync_as[2] = {0, 0}, offset_as[2] = {0, 0};
    bool stowed = false;
    double lift_m = 0;
    unsigned long tick = 0;  // the controller's tick when it answered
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
    if (!field(line, "tick", v)) return false;
    r.tick = std::strtoul(v.c_str(), nullptr, 10);
    if (!field(line, "mode", v)) return false;
    r.mode = v;
    if (field(line, "track", v)) r.track = v;
    if (!field(line, "act", v) || !numbers(v, r.act, 3)) return false;
    if (field(line, "skypol", v)) numbers(v, r.skypol, 2);
    if (field(line, "len", v)) numbers(v, r.len, 6);
    if (!field(line, "faults", v)) return false;
    r.faults = static_cast<unsigned>(std::strtoul(v.c_str(), nullptr, 16));
    if (field(line, "onsource", v)) r.on_source = v == "1";
    if (field(line, "corr", v)) r.corr = static_cast<unsigned>(std::strtoul(v.c_str(), nullptr, 16));
    if (field(line, "corrmode", v)) r.optical = v == "optical";
    if (field(line, "hpc", v)) {
        r.hpc = v;
        std::string c;
        if (v == "tripped" && field(line, "hpc_cause", c)) r.hpc += " " + c;
    }
    r.valid = true;
    s = r;
    return true;
}

bool parseInfo(const std::string& line, Info& out) {
    if (line.rfind("OK INFO", 0) != 0) return false;
    std::string v;
    Info r;
    double site[3];
    if (!field(line, "site", v) || !numbers(v, site, 3)) return false;
    r.lat = site[0];
    r.lon = site[1];
    r.height = site[2];
    if (field(line, "dut1", v)) r.dut1 = std::atof(v.c_str());
    if (field(line, "sync_arcsec", v)) numbers(v, r.sync_as, 2);
    if (field(line, "offset_arcsec", v)) numbers(v, r.offset_as, 2);
    if (field(line, "stowed", v)) r.stowed = v == "1";
    if (field(line, "lift_m", v)) r.lift_m = std::atof(v.c_str());
    if (!field(line, "tick", v)) return false;
    r.tick = std::strtoul(v.c_str(), nullptr, 10);
    r.valid = true;
    out = r;
    return true;
}

// UTC seconds since 1970 -> ERFA two-part UTC.
void utcJd(double utc_s, double& d1, double& d2) {
    const double days = std::floor(utc_s / 86400.0);
    d1 = 2440587.5 + days;
    d2 = (utc_s - days * 86400.0) / 86400.0;
}

double wrapPi(double a) {
    a = std::fmod(a + kPi, 2 * kPi);
    if (a < 0) a += 2 * kPi;
    return a - kPi;
}

// Great-circle distance (m) between two sites on a sphere of the Earth's mean radius, with the height.
double siteDistanceM(double lat1, double lon1, double h1, double lat2, double lon2, double h2) {
    const double a = std::sin((lat2 - lat1) * kDeg / 2), b = std::sin(wrapPi((lon2 - lon1) * kDeg) / 2);
    const double h = a * a + std::cos(lat1 * kDeg) * std::cos(lat2 * kDeg) * b * b;
    const double d = 2 * 6371000.0 * std::asin(std::sqrt(std::fmin(1.0, h)));
    return std::hypot(d, h2 - h1);
}

const char* kCorrNames[8] = {"PITCH", "THERMAL", "ROTATION", "CONE", "REFRACTION", "OT", "IT", "MODEL"};

class Hexapod : public INDI::Telescope, public INDI::GuiderInterface {
public:
    Hexapod() {
        setVersion(1, 1);
        setTelescopeConnection(CONNECTION_TCP);  // before initProperties, which makes the connection plugins
    }
    const char* getDefaultName() override { return "Hexapod"; }

    bool initProperties() override {
        INDI::Telescope::initProperties();
        SetTelescopeCapability(TELESCOPE_CAN_GOTO | TELESCOPE_CAN_SYNC | TELESCOPE_CAN_PARK | TELESCOPE_CAN_ABORT |
                                   TELESCOPE_HAS_TIME | TELESCOPE_HAS_LOCATION | TELESCOPE_CAN_CONTROL_TRACK |
                                   TELESCOPE_HAS_TRACK_MODE,
                               4);
        // The ACU tracks stars at the sidereal rate (with proper motion): no other mode, no custom rate.
        AddTrackMode("TRACK_SIDEREAL", "Sidereal", true);
        SetParkDataType(PARK_AZ_ALT);
        if (tcpConnection) {
            tcpConnection->setDefaultHost("127.0.0.1");
            tcpConnection->setDefaultPort(7700);
        }
        initGuiderProperties(getDeviceName(), GUIDE_TAB);
        setDriverInterface(getDriverInterface() | GUIDER_INTERFACE);
        IUFillNumber(&m_guideRate[0], "GUIDE_RATE_WE", "W/E rate (x sidereal)", "%.2f", 0.1, 1.0, 0.1, 0.5);
        IUFillNumber(&m_guideRate[1], "GUIDE_RATE_NS", "N/S rate (x sidereal)", "%.2f", 0.1, 1.0, 0.1, 0.5);
        IUFillNumberVector(&m_guideRateNP, m_guideRate, 2, getDeviceName(), "GUIDE_RATE", "Guiding rate", GUIDE_TAB, IP_RW, 60, IPS_IDLE);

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
        IUFillText(&m_fault[2], "HPC", "Safety level (HPC)", "none");
        IUFillTextVector(&m_faultTP, m_fault, 3, getDeviceName(), "HEXAPOD_STATUS", "ACU", "Hexapod", IP_RO, 60, IPS_IDLE);
        IUFillSwitch(&m_reset[0], "RESET", "Reset faults", ISS_OFF);
        IUFillSwitchVector(&m_resetSP, m_reset, 1, getDeviceName(), "HEXAPOD_RESET", "Fault reset", "Hexapod", IP_RW, ISR_ATMOST1, 60, IPS_IDLE);
        IUFillNumber(&m_sync[0], "DAZ", "dAz cos El (arcsec)", "%9.3f", -7200, 7200, 0, 0);
        IUFillNumber(&m_sync[1], "DEL", "dEl (arcsec)", "%9.3f", -7200, 7200, 0, 0);
        IUFillNumberVector(&m_syncNP, m_sync, 2, getDeviceName(), "HEXAPOD_SYNC_OFFSET", "Sync offset (ACU)", "Hexapod", IP_RO, 60, IPS_IDLE);
        IUFillNumber(&m_check[0], "SITE_M", "Site tolerance (m)", "%.0f", 0, 100000, 0, 100);
        IUFillNumber(&m_check[1], "TIME_S", "UTC tolerance (s)", "%.1f", 0, 3600, 0, 2);
        IUFillNumberVector(&m_checkNP, m_check, 2, getDeviceName(), "HEXAPOD_CLIENT_CHECK", "Client site/UTC check", OPTIONS_TAB, IP_RW, 60, IPS_IDLE);
        for (int i = 0; i < 8; ++i) IUFillSwitch(&m_corr[i], kCorrNames[i], kCorrNames[i], ISS_OFF);
        IUFillSwitchVector(&m_corrSP, m_corr, 8, getDeviceName(), "HEXAPOD_CORRECTIONS", "Corrections", "Hexapod", IP_RW, ISR_NOFMANY, 60, IPS_IDLE);
        IUFillSwitch(&m_corrMode[0], "RADIO", "Radio", ISS_OFF);
        IUFillSwitch(&m_corrMode[1], "OPTICAL", "Optical", ISS_OFF);
        IUFillSwitchVector(&m_corrModeSP, m_corrMode, 2, getDeviceName(), "HEXAPOD_CORR_MODE", "Correction mode", "Hexapod", IP_RW, ISR_1OFMANY, 60, IPS_IDLE);
        addDebugControl();
        setDefaultPollingPeriod(200);
        return true;
    }

    // libindi 1.9.9's Telescope::ISGetProperties defines TELESCOPE_INFO (aperture and focal length, zeros
    // here) and SCOPE_CONFIG_NAME for every client, on top of DefaultDevice's, which already sends every
    // defined property once. The ACU knows no optics, so the mount has no TELESCOPE_INFO: this is that
    // function without the two, and its GOTO-mount part (ACTIVE_DEVICES, DOME_POLICY) done once, after
    // which DefaultDevice sends them like every other defined property (docs/icd.md).
    void ISGetProperties(const char* dev) override {
        INDI::DefaultDevice::ISGetProperties(dev);
        if (m_gotProperties || !CanGOTO()) return;
        m_gotProperties = true;
        defineProperty(&ActiveDeviceTP);
        loadConfig(true, "ACTIVE_DEVICES");
        ISState ignored = ISS_OFF;
        if (IUGetConfigSwitch(getDeviceName(), DomePolicySP.name, DomePolicyS[DOME_IGNORED].name, &ignored) == 0) {
            DomePolicyS[DOME_IGNORED].s = ignored;
            DomePolicyS[DOME_LOCKS].s = ignored == ISS_ON ? ISS_OFF : ISS_ON;
        }
        defineProperty(&DomePolicySP);
    }

    bool updateProperties() override {
        INDI::Telescope::updateProperties();
        INumberVectorProperty* nps[] = {&m_horNP, &m_polValueNP, &m_polNP, &m_lenNP, &m_syncNP, &m_checkNP, &GuideNSNP, &GuideWENP, &m_guideRateNP};
        ISwitchVectorProperty* sps[] = {&m_polModeSP, &m_corrSP, &m_corrModeSP, &m_resetSP};
        if (isConnected()) {
            for (auto* p : nps) defineProperty(p);
            for (auto* p : sps) defineProperty(p);
            defineProperty(&m_faultTP);
            showAcuState();
        } else {
            for (auto* p : nps) deleteProperty(p->name);
            for (auto* p : sps) deleteProperty(p->name);
            deleteProperty(m_faultTP.name);
        }
        return true;
    }

    // The site comes from the ACU: never saved from a client (DefaultDevice's items and our own only).
    bool saveConfigItems(FILE* fp) override {
        INDI::DefaultDevice::saveConfigItems(fp);
        IUSaveConfigSwitch(fp, &SlewRateSP);
        IUSaveConfigNumber(fp, &m_guideRateNP);
        IUSaveConfigNumber(fp, &m_checkNP);
        return true;
    }

    bool Handshake() override {
        PortFD = tcpConnection->getPortFD();
        m_buf.clear();
        m_replies.clear();
        m_status = Status();
        m_info = Info();
        m_fresh_after_tick = 0;
        std::string r;
        if (!command("PING", r, false) || r.rfind("OK PONG", 0) != 0) {
            LOGF_ERROR("The ACU did not answer PING: '%s'", r.c_str());
            return false;
        }
        if (r.find("access=status") != std::string::npos) LOG_WARN("This client is outside the ACU's allowlist: status only.");
        if (!command("STATUS", r, false) || !parseStatus(" " + r.substr(r.find(' ') + 1), m_status)) {
            LOGF_ERROR("The ACU's STATUS is not readable: '%s'", r.c_str());
            return false;
        }
        if (!readInfo()) return false;
        if (!command("SUBSCRIBE 10", r, false)) return false;
        // Nothing of a previous connection is kept: the state is the ACU's now.
        m_target = Target::None;
        m_unparking = false;
        m_arrived = false;
        m_fault_word_shown = ~0u;
        m_link_up = true;
        m_last_line_s = monoS();
        m_motion_ns = m_motion_we = 0;
        m_site_warned = false;
        m_connect_pending = true;  // the first poll derives the state (the properties are defined by then)
        return true;
    }

    bool ISNewNumber(const char* dev, const char* name, double values[], char* names[], int n) override {
        if (dev && !std::strcmp(dev, getDeviceName())) {
            if (!std::strcmp(name, m_horNP.name)) {
                // A value INDI refuses (outside the property's range) changes nothing: no command.
                double az = m_hor[0].value, el = m_hor[1].value;
                for (int i = 0; i < n; ++i) {
                    if (!std::strcmp(names[i], "AZ")) az = values[i];
                    else if (!std::strcmp(names[i], "ALT")) el = values[i];
                }
                if (!(az >= 0 && az <= 360 && el >= 30 && el <= 90)) {
                    m_horNP.s = IPS_ALERT;
                    IDSetNumber(&m_horNP, "HORIZONTAL_COORD Az %g El %g refused: Az 0..360, El 30..90 deg; nothing sent", az, el);
                    return false;
                }
                char c[128];
                std::snprintf(c, sizeof c, "PRESET %.7f %.7f %.7f", az, el, m_polMode[0].s == ISS_ON ? m_polValue[0].value : 0.0);
                std::string r;
                if (!command(c, r)) {
                    m_horNP.s = IPS_ALERT;
                    IDSetNumber(&m_horNP, "PRESET refused: %s", r.c_str());
                    return false;
                }
                m_target = Target::Horizontal;
                TrackState = SCOPE_SLEWING;
                m_horNP.s = IPS_BUSY;
                IDSetNumber(&m_horNP, nullptr);
                return true;
            }
            if (!std::strcmp(name, m_polValueNP.name)) {
                if (IUUpdateNumber(&m_polValueNP, values, names, n) != 0) return false;
                m_polValueNP.s = IPS_OK;
                IDSetNumber(&m_polValueNP, nullptr);
                return true;
            }
            if (!std::strcmp(name, m_checkNP.name)) {
                if (IUUpdateNumber(&m_checkNP, values, names, n) != 0) return false;
                m_checkNP.s = IPS_OK;
                IDSetNumber(&m_checkNP, nullptr);
                return true;
            }
            if (!std::strcmp(name, m_guideRateNP.name)) {
                if (IUUpdateNumber(&m_guideRateNP, values, names, n) != 0) return false;
                m_guideRateNP.s = IPS_OK;
                IDSetNumber(&m_guideRateNP, nullptr);
                return true;
            }
            if (!std::strcmp(name, "GEOGRAPHIC_COORD")) {
                clientSite(values, names, n);
                return true;
            }
            if (!std::strcmp(name, GuideNSNP.name) || !std::strcmp(name, GuideWENP.name)) {
                processGuiderProperties(name, values, names, n);
                return true;
            }
        }
        return INDI::Telescope::ISNewNumber(dev, name, values, names, n);
    }

    bool ISNewText(const char* dev, const char* name, char* texts[], char* names[], int n) override {
        if (dev && !std::strcmp(dev, getDeviceName()) && !std::strcmp(name, "TIME_UTC")) {
            clientTime(texts, names, n);
            return true;
        }
        return INDI::Telescope::ISNewText(dev, name, texts, names, n);
    }

    bool ISNewSwitch(const char* dev, const char* name, ISState* states, char* names[], int n) override {
        if (dev && !std::strcmp(dev, getDeviceName())) {
            if (!std::strcmp(name, m_polModeSP.name)) {
                IUUpdateSwitch(&m_polModeSP, states, names, n);
                m_polModeSP.s = IPS_OK;
                IDSetSwitch(&m_polModeSP, nullptr);
                return true;
            }
            if (!std::strcmp(name, m_resetSP.name)) {
                std::string r;
                const bool ok = command("RESET", r, false);
                IUResetSwitch(&m_resetSP);
                m_resetSP.s = ok ? IPS_OK : IPS_ALERT;
                IDSetSwitch(&m_resetSP, "%s", r.c_str());
                return true;
            }
            if (!std::strcmp(name, m_corrSP.name)) {
                // Only the switches the client changed are sent; what is shown is the ACU's reply.
                for (int i = 0; i < n; ++i)
                    for (int k = 0; k < 8; ++k) {
                        if (std::strcmp(names[i], kCorrNames[k])) continue;
                        const bool on = states[i] == ISS_ON, was = (m_status.corr >> k) & 1u;
                        if (on == was) continue;
                        std::string r;
                        const std::string c = std::string("CORR ") + kCorrNames[k] + (on ? " ON" : " OFF");
                        if (!command(c.c_str(), r, false)) {
                            m_corrSP.s = IPS_ALERT;
                            IDSetSwitch(&m_corrSP, "%s: %s", c.c_str(), r.c_str());
                            return false;
                        }
                        m_status.corr = static_cast<unsigned>(std::strtoul(r.c_str() + 8, nullptr, 16));
                    }
                m_corrSP.s = IPS_OK;
                showCorrections(true);
                return true;
            }
            if (!std::strcmp(name, m_corrModeSP.name)) {
                const int k = IUFindOnSwitchIndex(&m_corrModeSP);
                ISwitchVectorProperty tmp = m_corrModeSP;
                ISwitch sw[2] = {m_corrMode[0], m_corrMode[1]};
                tmp.sp = sw;
                IUUpdateSwitch(&tmp, states, names, n);
                const bool optical = sw[1].s == ISS_ON;
                std::string r;
                if (!command(optical ? "CORR MODE OPTICAL" : "CORR MODE RADIO", r, false)) {
                    m_corrModeSP.s = IPS_ALERT;
                    IDSetSwitch(&m_corrModeSP, "%s", r.c_str());
                    return false;
                }
                (void)k;
                m_status.optical = optical;
                m_corrModeSP.s = IPS_OK;
                showCorrections(true);
                return true;
            }
        }
        const bool track_switch = dev && !std::strcmp(dev, getDeviceName()) && !std::strcmp(name, TrackStateSP.name);
        const bool r = INDI::Telescope::ISNewSwitch(dev, name, states, names, n);
        // libindi marks the mount Tracking as soon as SetTrackEnabled(true) returns; a track the ACU has
        // not yet reported on source (Goto from rest) is still Slewing, as after any other Goto.
        if (track_switch && TrackState == SCOPE_TRACKING && !m_arrived) {
            TrackState = SCOPE_SLEWING;
            showPosition(false);
        }
        return r;
    }

    bool ReadScopeStatus() override {
        const double now = monoS();
        if (!m_link_up) return true;  // the reconnection timer has it
        if (!drain(0) || now - m_last_line_s > kLinkSilenceS) {
            linkLost(now - m_last_line_s > kLinkSilenceS ? "no status line for 1 s" : "the ACU closed the connection");
            return true;
        }
        // A new mode can change the stow state: INFO before the state is derived from the line.
        if (m_status.valid && m_status.mode != m_last_mode) {
            m_last_mode = m_status.mode;
            m_want_info = true;
        }
        if (now - m_info_s > 1.0 || m_want_info) readInfo();
        if (!m_link_up) return true;
        stepMotion(now);
        if (m_status.valid) deriveState(m_connect_pending);
        m_connect_pending = false;
        return true;
    }

    bool Goto(double ra_h, double dec_deg) override {
        double ra_icrs = 0, dec_icrs = 0;
        toIcrs(ra_h, dec_deg, ra_icrs, dec_icrs);
        char c[160];
        std::snprintf(c, sizeof c, "TRACK RADEC %.9f %.8f %s %.6f", ra_icrs, dec_icrs,
                      m_polMode[1].s == ISS_ON ? "SKYPOL" : "HEXPOL", m_polValue[0].value);
        std::string r;
        if (!command(c, r)) {
            LOGF_ERROR("Goto refused by the ACU: %s", r.c_str());
            return false;
        }
        m_target = Target::Sky;
        m_arrived = false;
        m_goto_ra = ra_h;
        m_goto_dec = dec_deg;
        TrackState = SCOPE_SLEWING;
        LOGF_INFO("Slewing to RA %.6f h Dec %.6f deg (%s)", ra_h, dec_deg, r.c_str());
        return true;
    }

    bool Sync(double ra_h, double dec_deg) override {
        double ra_icrs = 0, dec_icrs = 0;
        toIcrs(ra_h, dec_deg, ra_icrs, dec_icrs);
        char c[128];
        std::snprintf(c, sizeof c, "SYNC RADEC %.9f %.8f", ra_icrs, dec_icrs);
        std::string r;
        if (!command(c, r)) {
            LOGF_ERROR("Sync refused by the ACU: %s", r.c_str());
            return false;
        }
        LOGF_INFO("Synced on RA %.6f h Dec %.6f deg: %s", ra_h, dec_deg, r.c_str());
        std::string v;
        if (field(r, "sync_arcsec", v)) numbers(v, m_info.sync_as, 2);
        showSync();
        m_want_info = true;
        return true;
    }

    bool Abort() override {
        std::string r;
        if (!command("STOP", r)) {
            LOGF_ERROR("STOP refused: %s", r.c_str());
            return false;
        }
        m_motion_ns = m_motion_we = 0;
        m_unparking = false;
        m_target = Target::None;
        TrackState = SCOPE_IDLE;
        return true;
    }

    bool Park() override {
        std::string r;
        if (!command("STOW", r)) {
            LOGF_ERROR("Park refused by the ACU: %s", r.c_str());
            return false;
        }
        m_target = Target::None;
        m_unparking = false;
        TrackState = SCOPE_PARKING;
        LOG_INFO("Parking (stow): Parked once the ACU reports the mount stowed.");
        return true;
    }

    bool UnPark() override {
        std::string r;
        if (!command("NEUTRAL", r)) {
            LOGF_ERROR("Unpark refused by the ACU: %s", r.c_str());
            return false;
        }
        m_unparking = true;
        TrackState = SCOPE_PARKING;  // the switch stays Busy until the ACU reports the neutral pose
        LOG_INFO("Unparking (to neutral): done once the ACU reports the neutral pose.");
        return true;
    }

    // Park = the ACU's stow: El 90 deg, hexpol 0, the jacks retracted, at the Az it had. No other pose
    // can be a park position; "current" is accepted only at El 90 (where the stow keeps the Az).
    bool SetCurrentPark() override {
        if (!m_status.valid || m_status.act[1] < 89.999) {
            LOGF_ERROR("The park position is the ACU's stow (El 90 deg): the current El %.4f deg cannot be it.", m_status.act[1]);
            return false;
        }
        SetAxis1Park(m_status.act[0]);
        SetAxis2Park(90.0);
        return true;
    }
    bool SetDefaultPark() override {
        SetAxis1Park(m_status.valid ? m_status.act[0] : 0.0);
        SetAxis2Park(90.0);
        return true;
    }
    bool SetParkPosition(double az, double alt) override {
        LOGF_ERROR("Park position Az %.3f Alt %.3f refused: the ACU parks in its stow pose (El 90 deg, jacks retracted).", az, alt);
        return false;
    }

    bool SetTrackMode(uint8_t mode) override { return mode == 0; }

    bool SetTrackEnabled(bool enabled) override {
        if (!enabled) return Abort();
        if (TrackState == SCOPE_TRACKING) return true;
        // Tracking on from rest: track the position the mount has now (as reported).
        return Goto(EqN[AXIS_RA].value, EqN[AXIS_DE].value);
    }

    bool SetSlewRate(int index) override { return index >= 0 && index < 4; }

    bool MoveNS(INDI_DIR_NS dir, TelescopeMotionCommand command) override {
        return startMotion(m_motion_ns, dir == DIRECTION_NORTH ? 1 : -1, command == MOTION_START);
    }
    bool MoveWE(INDI_DIR_WE dir, TelescopeMotionCommand command) override {
        return startMotion(m_motion_we, dir == DIRECTION_EAST ? 1 : -1, command == MOTION_START);
    }

    IPState GuideNorth(uint32_t ms) override { return guide(0, +1, ms); }
    IPState GuideSouth(uint32_t ms) override { return guide(0, -1, ms); }
    IPState GuideEast(uint32_t ms) override { return guide(1, +1, ms); }
    IPState GuideWest(uint32_t ms) override { return guide(1, -1, ms); }

private:
    enum class Target { None, Sky, Horizontal };

    // ---- the link -------------------------------------------------------------------------------

    // Reads what is there (waiting up to wait_ms for the first byte) and handles complete lines.
    bool drain(int wait_ms) {
        if (PortFD < 0) return false;
        pollfd p{PortFD, POLLIN, 0};
        const int pr = ::poll(&p, 1, wait_ms);
        if (pr < 0) return false;
        if (pr == 0) return true;
        char b[8192];
        const ssize_t n = ::recv(PortFD, b, sizeof b, MSG_DONTWAIT);
        if (n == 0) return false;
        if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
        m_buf.append(b, static_cast<std::size_t>(n));
        std::size_t e;
        while ((e = m_buf.find('\n')) != std::string::npos) {
            std::string line = m_buf.substr(0, e);
            m_buf.erase(0, e + 1);
            if (!line.empty() && line.back() == '\r') line.pop_back();
            if (line.rfind("TLM ", 0) == 0) {
                Status s;
                if (!parseStatus(line, s)) continue;
                m_last_line_s = monoS();
                m_status = s;
                // Only a record written after the ACU answered the INFO that followed the last
                // motion command shows that command taken (a record can be a tick older than a reply).
                if (s.tick > m_fresh_after_tick) m_fresh = true;
            } else {
                m_replies.push_back(line);
            }
        }
        return true;
    }

    // Sends one command line and waits (up to 3 s) for its one reply; true for "OK ...". A motion
    // command (the default) makes the status lines before its reply stale.
    bool command(const char* text, std::string& reply, bool motion = true) {
        reply.clear();
        if (!m_link_up && !isConnectedNow()) { reply = "not connected to the ACU"; return false; }
        if (PortFD < 0) { reply = "not connected to the ACU"; return false; }
        LOGF_DEBUG("-> %s", text);
        m_replies.clear();
        if (motion) {
            m_fresh = false;
            m_fresh_after_tick = ~0ul;
        }
        std::string line = std::string(text) + "\n";
        if (::send(PortFD, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
            reply = "send failed";
            if (motion) m_fresh_after_tick = 0;
            return false;
        }
        bool alive = true;
        for (int k = 0; k < 60 && m_replies.empty() && alive; ++k) alive = drain(50);
        if (m_replies.empty()) {
            reply = alive ? "no reply from the ACU" : "the ACU closed the connection";
            if (motion) m_fresh_after_tick = 0;
            return false;
        }
        reply = m_replies.front();
        m_replies.erase(m_replies.begin());
        LOGF_DEBUG("<- %s", reply.c_str());
        const bool ok = reply.rfind("OK", 0) == 0;
        if (motion) {
            // Taken: the ACU's tick now (INFO) marks the first record that can show it.
            if (!ok || !readInfo()) m_fresh_after_tick = 0;
        }
        return ok;
    }
    bool isConnectedNow() const { return PortFD >= 0; }

    bool readInfo() {
        std::string r;
        m_info_s = monoS();
        m_want_info = false;
        if (!command("INFO", r, false) || !parseInfo(r, m_info)) {
            if (m_link_up) LOGF_WARN("The ACU's INFO is not readable: '%s'", r.c_str());
            return false;
        }
        if (m_fresh_after_tick == ~0ul) m_fresh_after_tick = m_info.tick;
        m_lat = m_info.lat * kDeg;
        m_lon = m_info.lon * kDeg;
        m_height = m_info.height;
        m_dut1 = m_info.dut1;
        showSite();
        showSync();
        return true;
    }

    void linkLost(const char* why) {
        m_link_up = false;
        tcpConnection->Disconnect();
        PortFD = -1;
        m_backoff_s = 0.5;
        if (m_reconnect_timer < 0) m_reconnect_timer = IEAddTimer(500, reconnectTimer, this);
        LOGF_ERROR("Lost the ACU (%s): reconnecting, every %.1f s at first, then less often.", why, m_backoff_s);
        setLinkState(IPS_ALERT);
        IUSaveText(&m_fault[1], "no link");
        m_faultTP.s = IPS_ALERT;
        IDSetText(&m_faultTP, nullptr);
        EqNP.s = IPS_ALERT;
        IDSetNumber(&EqNP, nullptr);
    }

    // Reconnection on a timer of its own (with CONNECTION in Alert libindi's poll timer stops): a
    // quiet probe first (the connection plugin logs every failure), then the plugin's own connect
    // and our handshake. The wait doubles from 0.5 s up to 8 s.
    static void reconnectTimer(void* p) { static_cast<Hexapod*>(p)->reconnect(); }
    void reconnect() {
        m_reconnect_timer = -1;
        if (m_link_up || m_user_disconnect) return;
        if (probe() && tcpConnection->Connect() && m_link_up) {  // Connect() runs Handshake()
            LOG_INFO("The ACU is back: connected, state read from the ACU.");
            setLinkState(IPS_OK);
            SetTimer(getCurrentPollingPeriod());
            return;
        }
        m_backoff_s = std::fmin(8.0, m_backoff_s * 2);
        m_reconnect_timer = IEAddTimer(static_cast<int>(m_backoff_s * 1000), reconnectTimer, this);
    }

    bool Disconnect() override {
        m_user_disconnect = true;
        if (m_reconnect_timer >= 0) IERmTimer(m_reconnect_timer);
        m_reconnect_timer = -1;
        m_link_up = false;
        return INDI::Telescope::Disconnect();
    }
    bool Connect() override {
        m_user_disconnect = false;
        return INDI::Telescope::Connect();
    }

    bool probe() const {
        addrinfo hints{}, *res = nullptr;
        hints.ai_family = AF_INET;
        hints.ai_socktype = SOCK_STREAM;
        char port[16];
        std::snprintf(port, sizeof port, "%u", tcpConnection->port());
        if (getaddrinfo(tcpConnection->host(), port, &hints, &res) != 0 || !res) return false;
        const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
        bool ok = false;
        if (fd >= 0) {
            ::fcntl(fd, F_SETFL, O_NONBLOCK);
            int rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
            if (rc == 0) ok = true;
            else if (errno == EINPROGRESS) {
                pollfd p{fd, POLLOUT, 0};
                int err = 0;
                socklen_t len = sizeof err;
                ok = ::poll(&p, 1, 500) == 1 && getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0;
            }
            ::close(fd);
        }
        freeaddrinfo(res);
        return ok;
    }

    void setLinkState(IPState s) {
        auto c = getSwitch("CONNECTION");
        if (!c) return;
        c.setState(s);
        c.apply();
    }

    // ---- state from the ACU -----------------------------------------------------------------------

    // Every shown state from the newest status line (and INFO). `connect`: the first after a handshake.
    void deriveState(bool connect) {
        const Status& s = m_status;
        // Only a line that came after the last motion command's reply says what that command did.
        if (!connect && !m_fresh) {
            showPosition(false);
            return;
        }
        const bool tracking = s.mode == "track" || s.mode == "protrack";
        const bool at_rest = s.mode == "hold" || s.mode == "idle";
        INDI::Telescope::TelescopeStatus st = SCOPE_IDLE;
        if (at_rest && m_info.valid && m_info.stowed) st = SCOPE_PARKED;
        else if (s.mode == "stow") st = SCOPE_PARKING;
        else if (s.mode == "neutral") st = m_unparking ? SCOPE_PARKING : SCOPE_SLEWING;
        else if (s.mode == "preset") st = SCOPE_SLEWING;
        else if (tracking) {
            // Slewing until the ACU reports the new track joined and on source; after that a guide
            // pulse, manual motion or a sync (offsets the mount follows) is still Tracking.
            if (s.on_source && !m_arrived) {
                m_arrived = true;
                LOG_INFO("On source, tracking (the ACU reports onsource=1).");
            }
            st = m_arrived ? SCOPE_TRACKING : SCOPE_SLEWING;
        }
        if (!tracking) m_arrived = false;
        const INDI::Telescope::TelescopeStatus was = TrackState;
        const bool was_parked = isParked();
        if (connect) {
            SyncParkStatus(st == SCOPE_PARKED);  // one of the two switches On, from the ACU
            if (st == SCOPE_PARKING) parkBusy(false);
        } else if (st == SCOPE_PARKED) {
            if (!was_parked || was == SCOPE_PARKING) SyncParkStatus(true);
        } else if (was == SCOPE_PARKING && st != SCOPE_PARKING) {
            if (m_unparking && at_rest) {
                SyncParkStatus(false);  // at neutral
            } else {
                IUResetSwitch(&ParkSP);
                ParkS[1].s = ISS_ON;
                ParkSP.s = IPS_ALERT;
                IDSetSwitch(&ParkSP, "%s ended short of the %s pose (ACU mode %s)", m_unparking ? "Unparking" : "Parking",
                            m_unparking ? "neutral" : "stow", s.mode.c_str());
                IsParked = false;
            }
            m_unparking = false;
        } else if (st == SCOPE_PARKING && was != SCOPE_PARKING) {
            parkBusy(m_unparking);  // parking seen on the ACU (another client's STOW too)
        } else if (st != SCOPE_PARKING && was_parked) {
            SyncParkStatus(false);  // the ACU left the stow by another client's command
        }
        TrackState = st;
        if (m_target == Target::Horizontal && at_rest && m_horNP.s == IPS_BUSY) m_horNP.s = IPS_OK;
        showPosition(true);
        showTrackState(tracking);
        showFaults();
        showCorrections(false);
    }

    void parkBusy(bool unpark) {
        IUResetSwitch(&ParkSP);
        ParkS[unpark ? 1 : 0].s = ISS_ON;
        ParkSP.s = IPS_BUSY;
        IDSetSwitch(&ParkSP, nullptr);
    }

    // Pointing: the ACU's actual (Az, El) less its sync offset, at the record's UTC -> apparent RA/Dec of
    // date (ERFA: CIRS, then the equation of the origins moves it to the equinox of date).
    void skyPosition(double& ra_h, double& dec_deg, double& ri, double& di) const {
        const Status& s = m_status;
        double az = s.act[0] * kDeg, el = s.act[1] * kDeg;
        el -= m_info.sync_as[1] * kArcsec;
        const double c = std::cos(std::fmin(el + m_info.sync_as[1] * kArcsec, 89.9 * kDeg));
        az -= m_info.sync_as[0] * kArcsec / c;
        double u1, u2;
        utcJd(s.utc_s, u1, u2);
        eraAtoi13("A", az, kPi / 2 - el, u1, u2, m_dut1, m_lon, m_lat, m_height, 0, 0, 0, 0, 0, 0, &ri, &di);
        double t1, t2, a1, a2;
        eraUtctai(u1, u2, &a1, &a2);
        eraTaitt(a1, a2, &t1, &t2);
        ra_h = eraAnp(ri - eraEo06a(t1, t2)) / kDeg / 15.0;
        dec_deg = di / kDeg;
    }

    void showPosition(bool full) {
        const Status& s = m_status;
        if (!s.valid) return;
        double ra = 0, dec = 0, ri = 0, di = 0;
        skyPosition(ra, dec, ri, di);
        const bool fault = s.faults != 0;
        IPState eq = IPS_IDLE;
        switch (TrackState) {
            case SCOPE_SLEWING:
            case SCOPE_PARKING: eq = IPS_BUSY; break;
            case SCOPE_TRACKING: eq = IPS_OK; break;
            default: eq = IPS_IDLE; break;
        }
        if (fault) eq = IPS_ALERT;
        if (std::fabs(EqN[AXIS_RA].value - ra) > 1e-7 || std::fabs(EqN[AXIS_DE].value - dec) > 1e-6 || EqNP.s != eq) {
            EqN[AXIS_RA].value = ra;
            EqN[AXIS_DE].value = dec;
            EqNP.s = eq;
            IDSetNumber(&EqNP, nullptr);
        }
        if (!full) return;
        m_hor[0].value = s.act[0] < 0 ? s.act[0] + 360 : s.act[0];
        m_hor[1].value = s.act[1];
        if (fault) m_horNP.s = IPS_ALERT;
        else if (m_horNP.s == IPS_ALERT && m_target != Target::Horizontal) m_horNP.s = IPS_IDLE;
        IDSetNumber(&m_horNP, nullptr);
        m_pol[0].value = s.act[2];
        m_pol[1].value = s.skypol[1];
        IDSetNumber(&m_polNP, nullptr);
        for (int i = 0; i < 6; ++i) m_len[i].value = s.len[i];
        IDSetNumber(&m_lenNP, nullptr);
        // TIME_UTC shows the ACU's clock (every 10 s; a client's time is only compared with it).
        if (s.utc_s - m_time_shown_utc >= 10.0) {
            m_time_shown_utc = s.utc_s;
            showAcuTime();
        }
    }

    void showTrackState(bool tracking) {
        const ISState on = tracking ? ISS_ON : ISS_OFF;
        if (TrackStateS[TRACK_ON].s == on && TrackStateSP.s != IPS_ALERT) return;
        TrackStateS[TRACK_ON].s = on;
        TrackStateS[TRACK_OFF].s = tracking ? ISS_OFF : ISS_ON;
        TrackStateSP.s = tracking ? IPS_BUSY : IPS_IDLE;
        IDSetSwitch(&TrackStateSP, nullptr);
    }

    // One message per change of the fault word; the Alert goes when the ACU's faults clear.
    void showFaults() {
        const Status& s = m_status;
        const bool fault = s.faults != 0;
        char f[64];
        if (fault) std::snprintf(f, sizeof f, "0x%08x", s.faults);
        else std::snprintf(f, sizeof f, "none");
        const bool hpc_changed = std::strcmp(m_fault[2].text, s.hpc.c_str()) != 0;
        const bool changed = s.faults != m_fault_word_shown || std::strcmp(m_fault[1].text, s.mode.c_str()) || hpc_changed;
        if (!changed) return;
        const bool word_changed = s.faults != m_fault_word_shown;
        const bool first = m_fault_word_shown == ~0u;
        m_fault_word_shown = s.faults;
        IUSaveText(&m_fault[0], f);
        IUSaveText(&m_fault[1], s.mode.c_str());
        IUSaveText(&m_fault[2], s.hpc.c_str());
        if (hpc_changed && s.hpc.compare(0, 7, "tripped") == 0)
            LOGF_ERROR("HPC (independent safety level) %s: the drives are off; RESET once the cause is gone.", s.hpc.c_str());
        m_faultTP.s = fault ? IPS_ALERT : IPS_OK;
        if (word_changed && fault) {
            IDSetText(&m_faultTP, nullptr);
            LOGF_ERROR("ACU faults %s (mode %s): the mount is held; RESET (HEXAPOD_RESET) once the cause is gone.", f, s.mode.c_str());
        } else if (word_changed && !first) {
            IDSetText(&m_faultTP, nullptr);
            LOG_INFO("ACU faults cleared.");
        } else {
            IDSetText(&m_faultTP, nullptr);
        }
    }

    void showCorrections(bool force) {
        const Status& s = m_status;
        bool changed = force;
        for (int i = 0; i < 8; ++i) {
            const ISState v = ((s.corr >> i) & 1u) ? ISS_ON : ISS_OFF;
            changed |= m_corr[i].s != v;
            m_corr[i].s = v;
        }
        const ISState opt = s.optical ? ISS_ON : ISS_OFF;
        changed |= m_corrMode[1].s != opt;
        m_corrMode[1].s = opt;
        m_corrMode[0].s = s.optical ? ISS_OFF : ISS_ON;
        if (!changed) return;
        if (m_corrSP.s == IPS_IDLE) m_corrSP.s = IPS_OK;
        if (m_corrModeSP.s == IPS_IDLE) m_corrModeSP.s = IPS_OK;
        IDSetSwitch(&m_corrSP, nullptr);
        IDSetSwitch(&m_corrModeSP, nullptr);
    }

    void showSite() {
        LocationN[LOCATION_LATITUDE].value = m_info.lat;
        LocationN[LOCATION_LONGITUDE].value = m_info.lon < 0 ? m_info.lon + 360 : m_info.lon;
        LocationN[LOCATION_ELEVATION].value = m_info.height;
        LocationNP.s = IPS_OK;
        IDSetNumber(&LocationNP, nullptr);
    }

    void showSync() {
        m_sync[0].value = m_info.sync_as[0];
        m_sync[1].value = m_info.sync_as[1];
        m_syncNP.s = IPS_OK;
        IDSetNumber(&m_syncNP, nullptr);
    }

    void showAcuTime() {
        if (!m_status.valid) return;
        const std::time_t t = static_cast<std::time_t>(m_status.utc_s);
        std::tm tm{};
        gmtime_r(&t, &tm);
        char b[32];
        std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%S", &tm);
        IUSaveText(&TimeT[0], b);
        if (!TimeT[1].text || !*TimeT[1].text) IUSaveText(&TimeT[1], "0");
        TimeTP.s = IPS_OK;
        IDSetText(&TimeTP, nullptr);
    }

    // A state shown before the first status line of this connection (updateProperties).
    void showAcuState() {
        showSite();
        showSync();
        showAcuTime();
        m_time_shown_utc = m_status.utc_s;
        showCorrections(true);
        showFaults();
    }

    // ---- what a client asks -----------------------------------------------------------------------

    // GEOGRAPHIC_COORD from a client: the ACU's site stays (it belongs to the mount configuration);
    // one warning for each differing client site, and the ACU's site shown again.
    void clientSite(double values[], char* names[], int n) {
        double lat = m_info.lat, lon = m_info.lon, h = m_info.height;
        for (int i = 0; i < n; ++i) {
            if (!std::strcmp(names[i], "LAT")) lat = values[i];
            else if (!std::strcmp(names[i], "LONG")) lon = values[i] > 180 ? values[i] - 360 : values[i];
            else if (!std::strcmp(names[i], "ELEV")) h = values[i];
        }
        const double d = siteDistanceM(lat, lon, h, m_info.lat, m_info.lon, m_info.height);
        const bool same_as_warned = m_site_warned && lat == m_warned_site[0] && lon == m_warned_site[1] && h == m_warned_site[2];
        if (m_info.valid && d > m_check[0].value && !same_as_warned) {
            LOGF_WARN("The client's site (%.5f, %.5f, %.0f m) is %.0f m from the ACU's (%.5f, %.5f, %.0f m): the ACU's site is kept.",
                      lat, lon, h, d, m_info.lat, m_info.lon, m_info.height);
            m_site_warned = true;
            m_warned_site[0] = lat;
            m_warned_site[1] = lon;
            m_warned_site[2] = h;
        }
        showSite();
    }

    // TIME_UTC from a client: compared with the ACU's UTC (a warning past the tolerance); the ACU keeps its clock.
    void clientTime(char* texts[], char* names[], int n) {
        const char* utc = nullptr;
        const char* off = nullptr;
        for (int i = 0; i < n; ++i) {
            if (!std::strcmp(names[i], "UTC")) utc = texts[i];
            else if (!std::strcmp(names[i], "OFFSET")) off = texts[i];
        }
        if (off) IUSaveText(&TimeT[1], off);
        std::tm tm{};
        if (!utc || !strptime(utc, "%Y-%m-%dT%H:%M:%S", &tm)) {
            TimeTP.s = IPS_ALERT;
            IDSetText(&TimeTP, "TIME_UTC '%s' is not YYYY-MM-DDTHH:MM:SS", utc ? utc : "");
            return;
        }
        const double client = static_cast<double>(timegm(&tm));
        // The ACU's UTC now: the newest record's, advanced by the time since it arrived.
        const double acu = m_status.utc_s + (monoS() - m_last_line_s);
        if (m_status.valid && std::fabs(client - acu) > m_check[1].value)
            LOGF_WARN("The client's UTC %s differs from the ACU's by %.1f s: the ACU keeps its own clock.", utc, client - acu);
        showAcuTime();
    }

    // ICRS for the ICD from INDI's apparent RA/Dec of date (CIRS + the equation of the origins).
    void toIcrs(double ra_h, double dec_deg, double& ra_icrs_h, double& dec_icrs_deg) const {
        const double now = m_status.valid ? m_status.utc_s : static_cast<double>(std::time(nullptr));
        double u1, u2, a1, a2, t1, t2;
        utcJd(now, u1, u2);
        eraUtctai(u1, u2, &a1, &a2);
        eraTaitt(a1, a2, &t1, &t2);
        const double ri = eraAnp(ra_h * 15.0 * kDeg + eraEo06a(t1, t2));
        double rc = 0, dc = 0, eo = 0;
        eraAtic13(ri, dec_deg * kDeg, t1, t2, &rc, &dc, &eo);
        ra_icrs_h = eraAnp(rc) / kDeg / 15.0;
        dec_icrs_deg = dc / kDeg;
    }

    // (dAz cos El, dEl) on the sky, arcsec, of a move by dn (north) and de (east) arcsec from the
    // current position: both places through ERFA's CIRS -> observed (no refraction, as the ACU's act).
    void skyToAzEl(double dn_as, double de_as, double& daz_as, double& del_as) const {
        double ra = 0, dec = 0, ri = 0, di = 0;
        skyPosition(ra, dec, ri, di);
        double u1, u2;
        utcJd(m_status.utc_s, u1, u2);
        double a[2], z[2], h, d, r;
        const double ri2 = ri + de_as * kArcsec / std::cos(di), di2 = di + dn_as * kArcsec;
        eraAtio13(ri, di, u1, u2, m_dut1, m_lon, m_lat, m_height, 0, 0, 0, 0, 0, 0, &a[0], &z[0], &h, &d, &r);
        eraAtio13(ri2, di2, u1, u2, m_dut1, m_lon, m_lat, m_height, 0, 0, 0, 0, 0, 0, &a[1], &z[1], &h, &d, &r);
        const double el = kPi / 2 - z[0];
        daz_as = wrapPi(a[1] - a[0]) * std::cos(std::fmin(el, 89.9 * kDeg)) / kArcsec;
        del_as = (z[0] - z[1]) / kArcsec;
    }

    // A timed guide pulse: a short offset (GUIDE) of the guide rate times the pulse length.
    IPState guide(int axis, int sign, uint32_t ms) {
        const double rate = m_guideRate[axis == 0 ? 1 : 0].value * kSiderealArcsecPerS;
        const double amount = sign * rate * ms / 1000.0;
        double daz = 0, del = 0;
        if (axis == 0) skyToAzEl(amount, 0, daz, del);
        else skyToAzEl(0, amount, daz, del);
        char c[96];
        std::snprintf(c, sizeof c, "GUIDE %.3f %.3f", daz, del);
        std::string r;
        if (!command(c, r)) {
            LOGF_ERROR("Guide pulse refused by the ACU: %s", r.c_str());
            return IPS_ALERT;
        }
        LOGF_DEBUG("Guide %s %u ms: %s", axis == 0 ? (sign > 0 ? "N" : "S") : (sign > 0 ? "E" : "W"), ms, r.c_str());
        std::string v;
        if (field(r, "offset_arcsec", v)) numbers(v, m_info.offset_as, 2);
        m_guide_axis[axis] = axis == 0 ? AXIS_DE : AXIS_RA;
        // The pulse is done when its time is over (the ACU ramps the offset in at once for a few arcsec).
        IEAddTimer(static_cast<int>(ms), axis == 0 ? guideDoneNs : guideDoneWe, this);
        return IPS_BUSY;
    }
    static void guideDoneNs(void* p) { static_cast<Hexapod*>(p)->GuideComplete(AXIS_DE); }
    static void guideDoneWe(void* p) { static_cast<Hexapod*>(p)->GuideComplete(AXIS_RA); }

    // Manual motion moves the tracked position by offsets (GUIDE, at the slew rate): only in a track.
    bool startMotion(int& axis_state, int sign, bool start) {
        if (!start) {
            axis_state = 0;
            return true;
        }
        if (m_status.mode != "track" && m_status.mode != "protrack") {
            LOG_ERROR("Manual motion moves a track's position (offsets of at most 2 deg): start a track first.");
            return false;
        }
        axis_state = sign;
        m_motion_last_s = monoS();
        return true;
    }

    void stepMotion(double now) {
        if (!m_motion_ns && !m_motion_we) return;
        const double dt = std::fmin(0.5, now - m_motion_last_s);
        m_motion_last_s = now;
        int idx = IUFindOnSwitchIndex(&SlewRateSP);
        if (idx < 0 || idx > 3) idx = 1;
        const double step = kSlewRates[idx] * dt;
        double daz = 0, del = 0;
        skyToAzEl(m_motion_ns * step, m_motion_we * step, daz, del);
        char c[96];
        std::snprintf(c, sizeof c, "GUIDE %.3f %.3f", daz, del);
        std::string r;
        if (!command(c, r)) {
            LOGF_ERROR("Manual motion stopped: %s", r.c_str());
            m_motion_ns = m_motion_we = 0;
            IUResetSwitch(&MovementNSSP);
            IUResetSwitch(&MovementWESP);
            MovementNSSP.s = MovementWESP.s = IPS_ALERT;
            IDSetSwitch(&MovementNSSP, nullptr);
            IDSetSwitch(&MovementWESP, nullptr);
        }
    }

    std::string m_buf;
    std::vector<std::string> m_replies;
    Status m_status;
    Info m_info;
    bool m_fresh = false;  // a status line shows the last motion command taken (or none is out)
    unsigned long m_fresh_after_tick = 0;  // records up to this tick predate it (~0: not known yet)
    bool m_link_up = false;
    double m_last_line_s = 0, m_info_s = 0, m_backoff_s = 0.5;
    int m_reconnect_timer = -1;
    bool m_connect_pending = false;
    bool m_user_disconnect = false;
    bool m_want_info = false;
    std::string m_last_mode;
    Target m_target = Target::None;
    bool m_unparking = false;
    bool m_arrived = false;  // the current track has been on source since its TRACK
    double m_goto_ra = 0, m_goto_dec = 0;
    unsigned m_fault_word_shown = ~0u;
    bool m_site_warned = false;
    bool m_gotProperties = false;  // the first getProperties has defined the GOTO-mount properties
    double m_warned_site[3] = {0, 0, 0};
    double m_time_shown_utc = 0;
    int m_motion_ns = 0, m_motion_we = 0;
    double m_motion_last_s = 0;
    INDI_EQ_AXIS m_guide_axis[2] = {AXIS_DE, AXIS_RA};
    double m_lat = 0, m_lon = 0, m_height = 0, m_dut1 = 0;  // the ACU's (INFO)

    INumber m_hor[2], m_polValue[1], m_pol[2], m_len[6], m_sync[2], m_check[2], m_guideRate[2];
    INumberVectorProperty m_horNP, m_polValueNP, m_polNP, m_lenNP, m_syncNP, m_checkNP, m_guideRateNP;
    ISwitch m_polMode[2], m_corr[8], m_corrMode[2], m_reset[1];
    ISwitchVectorProperty m_polModeSP, m_corrSP, m_corrModeSP, m_resetSP;
    IText m_fault[3] = {};
    ITextVectorProperty m_faultTP;
};

std::unique_ptr<Hexapod> g_hexapod(new Hexapod());

}  // namespace
