// Pointing-run files (docs/pointing.md): one optical pointing run, the header values (`# key=value`,
// gamma_deg required) and one row per CCD image; the CSV reader (bad rows named by line and reason)
// and writer.
#pragma once
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace sim {

struct PointingRow {
    std::string utc;       // ISO 8601, informational
    std::string star;      // name, no comma
    double ra_h = 0.0;     // h, 0..24
    double dec_deg = 0.0;  // deg
    double az_deg = 0.0;   // actual position the ACU reported for the image, 0..360
    double el_deg = 0.0;   // 0..90
    double hexpol_deg = 0.0;
    double dx_arcsec = 0.0;  // the star's offset from the CCD centre along the CCD axes, on the sky
    double dy_arcsec = 0.0;
};

struct PointingRun {
    double gamma_deg = 0.0;  // CCD rotation to the sky (seed eq. 1)
    std::vector<std::pair<std::string, std::string>> header;  // every `# key=value` line but gamma_deg
    std::vector<PointingRow> rows;
};

// The bounded reader's limits for a pointing-run file (host-sim/text_file.hpp).
constexpr std::size_t kMaxPointingRunBytes = 64000000;
constexpr std::size_t kMaxPointingLineBytes = 4096;

constexpr const char* kPointingColumns = "utc,star,ra_h,dec_deg,az_deg,el_deg,hexpol_deg,dx_arcsec,dy_arcsec";

// Parses the CSV text. On error returns false with `err` = "NAME:LINE: reason" and leaves `out` as it was.
bool parsePointingRun(const std::string& text, const std::string& name, PointingRun& out, std::string& err);
// Reads a file (the error also names an unreadable file).
bool readPointingRun(const std::string& path, PointingRun& out, std::string& err);
// Writes the run (angles to 1e-9 deg, offsets to 1e-4 arcsec).
std::string formatPointingRun(const PointingRun& run);

}  // namespace sim
