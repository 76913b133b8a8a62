// The model's constant terms CA (cross-elevation) and IE (elevation zero) of the GBT note: value,
// partials against central differences, and the set file (new keys parse, old sets without them load).
#include <cmath>
#include <cstring>
#include <string>
#include <vector>
#include "CppUTest/TestHarness.h"
#include "corrections/correction_set.hpp"
#include "corrections/model.hpp"

namespace corrtest {
const corr::CorrectionSet& richSet();
}

using namespace corr;
using kin::kArcsec;
using kin::kDeg;

TEST_GROUP(CorrModelConstants) {
    // Each term alone, its offset and partials at (az, el, hexpol), and the central differences.
    static void checkTerm(double ModelCoefficients::*term, double want_xi, double want_eta) {
        ModelCoefficients m;
        m.*term = 30 * kArcsec;
        const double h = 1e-6;
        for (double az = 5; az < 360; az += 50)
            for (double el = 31; el <= 89; el += 9)
                for (double hp = -20; hp <= 20; hp += 20) {
                    auto eval = [&](double A, double E) {
                        const Angles a = makeAngles(A, E, hp * kDeg, std::sin(hp * kDeg), std::cos(hp * kDeg));
                        return modelOffset(m, a, prepareModel(m, Inputs()));
                    };
                    const double A = az * kDeg, E = el * kDeg;
                    const SkyOffset o = eval(A, E);
                    DOUBLES_EQUAL(want_xi, o.xi / kArcsec, 1e-12);
                    DOUBLES_EQUAL(want_eta, o.eta / kArcsec, 1e-12);
                    const SkyOffset pa = eval(A + h, E), ma = eval(A - h, E), pe = eval(A, E + h), me = eval(A, E - h);
                    DOUBLES_EQUAL((pa.xi - ma.xi) / (2 * h), o.xi_az, 1e-12);
                    DOUBLES_EQUAL((pe.xi - me.xi) / (2 * h), o.xi_el, 1e-12);
                    DOUBLES_EQUAL((pa.eta - ma.eta) / (2 * h), o.eta_az, 1e-12);
                    DOUBLES_EQUAL((pe.eta - me.eta) / (2 * h), o.eta_el, 1e-12);
                }
    }
};

TEST(CorrModelConstants, CaIsAConstantCrossElevationOffset) { checkTerm(&ModelCoefficients::ca, 30.0, 0.0); }
TEST(CorrModelConstants, IeIsAConstantElevationOffset) { checkTerm(&ModelCoefficients::ie, 0.0, 30.0); }

// The set file: ca_arcsec / ie_arcsec written and read back; a set written before they existed
// (no such lines) still loads, with both 0.
TEST(CorrModelConstants, SetFileKeysAndOldSets) {
    static CorrectionSet s, back, old;
    s = corrtest::richSet();
    s.telescope.model.ca = -12.5 * kArcsec;
    s.telescope.model.ie = 7.25 * kArcsec;
    std::vector<char> buf(4u << 20);
    const std::size_t n = formatCorrectionSet(s, buf.data(), buf.size());
    CHECK(n > 0);
    std::string text(buf.data(), n);
    ParseError pe;
    CHECK_TEXT(parseCorrectionSet(text.data(), text.size(), back, pe), pe.reason);
    DOUBLES_EQUAL(-12.5, back.telescope.model.ca / kArcsec, 1e-12);
    DOUBLES_EQUAL(7.25, back.telescope.model.ie / kArcsec, 1e-12);
    for (const char* key : {"ca_arcsec", "ie_arcsec"}) {
        const std::size_t at = text.find(std::string("\n") + key + " ");
        CHECK(at != std::string::npos);
        text.erase(at + 1, text.find('\n', at + 1) - at);
    }
    old.telescope.model.ca = old.telescope.model.ie = 1.0;
    CHECK_TEXT(parseCorrectionSet(text.data(), text.size(), old, pe), pe.reason);
    DOUBLES_EQUAL(0.0, old.telescope.model.ca, 0.0);
    DOUBLES_EQUAL(0.0, old.telescope.model.ie, 0.0);
    DOUBLES_EQUAL(s.telescope.model.ia, old.telescope.model.ia, 1e-15);
}
