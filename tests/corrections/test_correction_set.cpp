#include <thread>
#include "CppUTest/TestHarness.h"
#include "corrections/correction_set.hpp"
#include "tests/support/alloc_counter.hpp"

namespace corrtest {
const corr::CorrectionSet& richSet();
std::string formatted(const corr::CorrectionSet& s);
}

using namespace corr;

namespace {

std::vector<std::string> splitLines(const std::string& text) {
    std::vector<std::string> out;
    std::stringstream ss(text);
    std::string l;
    while (std::getline(ss, l)) out.push_back(l);
    return out;
}
std::string join(const std::vector<std::string>& lines) {
    std::string s;
    for (const auto& l : lines) s += l + "\n";
    return s;
}
// Index of the first line starting with `prefix` (at or after `from`).
int find(const std::vector<std::string>& lines, const std::string& prefix, int from = 0) {
    for (int i = from; i < static_cast<int>(lines.size()); ++i)
        if (lines[i].compare(0, prefix.size(), prefix) == 0) return i;
    FAIL(("no line starting with " + prefix).c_str());
    return -1;
}

CorrectionSet& destination() {
    static CorrectionSet d;
    return d;
}
CorrectionSet& sentinel() {
    static CorrectionSet s;
    return s;
}

// The text must be rejected at `line` with `reason` in the message, and the destination untouched.
void expectReject(const std::string& text, int line, const char* reason) {
    CorrectionSet& dst = destination();
    std::memcpy(static_cast<void*>(&dst), &sentinel(), sizeof dst);
    ParseError err;
    const bool ok = parseCorrectionSet(text.data(), text.size(), dst, err);
    if (ok) FAIL(("accepted a bad file, expected: " + std::string(reason)).c_str());
    if (!std::strstr(err.reason, reason)) FAIL((std::string("reason '") + err.reason + "' lacks '" + reason + "'").c_str());
    LONGS_EQUAL(line, err.line);
    CHECK(std::memcmp(&dst, &sentinel(), sizeof dst) == 0);
}

}  // namespace

TEST_GROUP(CorrParse) {
    std::string text;
    std::vector<std::string> lines;
    void setup() override {
        text = corrtest::formatted(corrtest::richSet());
        lines = splitLines(text);
        CorrectionSet& s = sentinel();
        std::memset(static_cast<void*>(&s), 0x5a, sizeof s);  // every byte known, unlike any parse result
    }
};

// Writing a set and parsing it back gives the same set (to the last digit or so of the unit scaling).
TEST(CorrParse, FormatParseRoundTrip) {
    CorrectionSet& out = destination();
    ParseError err;
    CHECK_TEXT(parseCorrectionSet(text.data(), text.size(), out, err), err.reason);
    const CorrectionSet& s = corrtest::richSet();
    STRCMP_EQUAL(s.label, out.label);
    LONGS_EQUAL(s.defaults.enabled, out.defaults.enabled);
    for (int i = 0; i < 6; ++i) {
        for (int k = 0; k < kPitchOrder; ++k) DOUBLES_EQUAL(s.jack.pitch[i].a[k], out.jack.pitch[i].a[k], 0.0);
        DOUBLES_EQUAL(s.jack.sensor_pos_m[i][2], out.jack.sensor_pos_m[i][2], 0.0);
        DOUBLES_EQUAL(s.jack.beta_ref[i], out.jack.beta_ref[i], 1e-15);
    }
    DOUBLES_EQUAL(s.telescope.ot.hy, out.telescope.ot.hy, 1e-18);
    DOUBLES_EQUAL(s.telescope.model.kx, out.telescope.model.kx, 1e-20);
    DOUBLES_EQUAL(s.telescope.model.windup_rate, out.telescope.model.windup_rate, 1e-18);
    const InterpolationTable &a = s.telescope.it, &b = out.telescope.it;
    LONGS_EQUAL(a.n_az * 100 + a.n_el * 10 + a.n_pol, b.n_az * 100 + b.n_el * 10 + b.n_pol);
    for (int k = 0; k < a.n_az; ++k) DOUBLES_EQUAL(a.az[k], b.az[k], 1e-15);
    for (int k = 0; k < kItMaxNodes; ++k) {
        DOUBLES_EQUAL(a.daz[k], b.daz[k], 1e-18);
        DOUBLES_EQUAL(a.del[k], b.del[k], 1e-18);
    }
}

TEST(CorrParse, HandWrittenMinimalFile) {
    const char* t =
        "# minimal\n"
        "begin corrections 1\n"
        "label site test\n"
        "begin options\nmode optical\nenable pitch it\nend options\n"
        "begin pitch\n"
        "jack 1 4.5 1.7 2e-5 -1e-5 0 0 0 0 0 0 0 3e-6\njack 2 4.5 1.7 0 0 0 0 0 0 0 0 0 0\n"
        "jack 3 4.5 1.7 0 0 0 0 0 0 0 0 0 0\njack 4 4.5 1.7 0 0 0 0 0 0 0 0 0 0\n"
        "jack 5 4.5 1.7 0 0 0 0 0 0 0 0 0 0\njack 6 4.5 1.7 0 0 0 0 0 0 0 0 0 0\nend pitch\n"
        "begin thermal\nsensors 1 0.5 2.5 4.5\nsensors 2 0.5 2.5 4.5\nsensors 3 0.5 2.5 4.5\n"
        "sensors 4 0.5 2.5 4.5\nsensors 5 0.5 2.5 4.5\nsensors 6 0.5 2.5 4.5\nend thermal\n"
        "begin rotation\nbeta_ref_deg 1 10\nbeta_ref_deg 2 0\nbeta_ref_deg 3 0\nbeta_ref_deg 4 0\n"
        "beta_ref_deg 5 0\nbeta_ref_deg 6 -90\nend rotation\n"
        "begin ot\nhx_arcsec 300   # OT tilt\nend ot\n"
        "begin it\naz_deg 0\nel_deg 30 60\nhexpol_deg 0\nnode 1 1 1 10 -5\nnode 1 2 1 20 5\nend it\n"
        "end corrections\n";
    CorrectionSet& out = destination();
    ParseError err;
    CHECK_TEXT(parseCorrectionSet(t, std::strlen(t), out, err), err.reason);
    STRCMP_EQUAL("site test", out.label);
    CHECK(out.defaults.mode == Mode::Optical);
    LONGS_EQUAL(kPitch | kIt, out.defaults.enabled);
    DOUBLES_EQUAL(7.5029296875e-6, pitchCorrection(out.jack.pitch[0], 5.35), 1e-18);  // as in CorrPitch
    DOUBLES_EQUAL(-90 * kin::kDeg, out.jack.beta_ref[5], 1e-15);
    DOUBLES_EQUAL(300 * kin::kArcsec, out.telescope.ot.hx, 1e-18);
    DOUBLES_EQUAL(0.0, out.telescope.ot.hy, 0.0);
    DOUBLES_EQUAL(680.0, out.telescope.refraction.weather.pressure_hpa, 0.0);  // default
    // IT at El 45: halfway between 10" and 20" (float nodes: within 2^-24 x 20" = 1.2e-6").
    DOUBLES_EQUAL(15.0, interpolate(out.telescope.it, 1.0, 45 * kin::kDeg, 0).daz / kin::kArcsec, 2e-6);
}

TEST(CorrParse, RejectsBadVersionAndHeader) {
    lines[0] = "begin corrections 2";
    expectReject(join(lines), 1, "version");
    lines[0] = "begin pitch";
    expectReject(join(lines), 1, "must start with");
    expectReject("", 1, "empty");
    expectReject("# only a comment\n\n", 2, "empty");
}

TEST(CorrParse, RejectsWrongCounts) {
    int i = find(lines, "jack 3 ");
    lines[i] = lines[i].substr(0, lines[i].rfind(' '));  // nine coefficients
    expectReject(join(lines), i + 1, "takes 13 values");  // index, centre, half range, 10
}

TEST(CorrParse, RejectsNonNumbersAndNaN) {
    std::vector<std::string> a = lines;
    int i = find(a, "hx_arcsec");
    a[i] = "hx_arcsec 12x";
    expectReject(join(a), i + 1, "not a finite number");
    a = lines;
    i = find(a, "pressure_hpa");
    a[i] = "pressure_hpa nan";
    expectReject(join(a), i + 1, "not a finite number");
    a[i] = "pressure_hpa inf";
    expectReject(join(a), i + 1, "not a finite number");
    a[i] = "pressure_hpa 1e999";
    expectReject(join(a), i + 1, "not a finite number");
    a = lines;
    i = find(a, "node 2 1 1");
    a[i] = "node 2 1 one 1 1";
    expectReject(join(a), i + 1, "index");
}

TEST(CorrParse, RejectsOutOfRange) {
    std::vector<std::string> a = lines;
    int i = find(a, "humidity_pct");
    a[i] = "humidity_pct 120";
    expectReject(join(a), i + 1, "out of range");
    a = lines;
    i = find(a, "beta_ref_deg 2");
    a[i] = "beta_ref_deg 7 0";
    expectReject(join(a), i + 1, "out of range 1..6");
    a = lines;
    i = find(a, "sensors 5");
    a[i] = "sensors 5 1.0 3.0 2.0";
    expectReject(join(a), i + 1, "must increase");
    a = lines;
    i = find(a, "jack 2 ");
    a[i] = "jack 2 4.5 1.7 0.009 0 0 0 0 0 0 0 0 0.009";  // slope bound (0.009 + 0.09)/1.7 > 0.01
    expectReject(join(a), i + 1, "slope bound");
    a = lines;
    i = find(a, "az_deg");
    a[i] = "az_deg 0 90 360";
    expectReject(join(a), i + 1, "out of range");
}

TEST(CorrParse, RejectsNonMonotonicGrid) {
    int i = find(lines, "el_deg");
    lines[i] = "el_deg 30 40 55 50 80 85 90";
    expectReject(join(lines), i + 1, "strictly increasing");
}

TEST(CorrParse, RejectsUnknownKeysAndSections) {
    std::vector<std::string> a = lines;
    int i = find(a, "ia_arcsec");
    a.insert(a.begin() + i, "ib_arcsec 3");
    expectReject(join(a), i + 1, "unknown key 'ib_arcsec'");
    a = lines;
    i = find(a, "begin cone");
    a[i] = "begin cones";
    expectReject(join(a), i + 1, "unknown section");
    a = lines;
    i = find(a, "begin options");
    a.insert(a.begin() + i, "mode radio");
    expectReject(join(a), i + 1, "outside a section");
}

TEST(CorrParse, RejectsDuplicates) {
    std::vector<std::string> a = lines;
    int end = find(a, "end corrections");
    a.insert(a.begin() + end, {"begin ot", "hx_arcsec 1", "end ot"});
    expectReject(join(a), end + 1, "duplicate section 'ot'");
    a = lines;
    int i = find(a, "ia_arcsec");
    a.insert(a.begin() + i + 1, a[i]);
    expectReject(join(a), i + 2, "duplicate key");
    a = lines;
    i = find(a, "node 3 2 1");
    a[i + 1] = a[i];
    expectReject(join(a), i + 2, "duplicate node");
    a = lines;
    i = find(a, "jack 4 ");
    a[i + 1] = a[i];
    expectReject(join(a), i + 2, "duplicate jack");
}

TEST(CorrParse, RejectsMissingEntries) {
    std::vector<std::string> a = lines;
    int i = find(a, "sensors 4");
    a.erase(a.begin() + i);
    expectReject(join(a), find(a, "end thermal") + 1, "lacks jack 4");
    a = lines;
    i = find(a, "node 7 3 2");
    a.erase(a.begin() + i);
    expectReject(join(a), find(a, "end it") + 1, "349 of 350 nodes");
    a = lines;
    const int b = find(a, "begin rotation"), e = find(a, "end rotation");
    a.erase(a.begin() + b, a.begin() + e + 1);
    expectReject(join(a), find(a, "end corrections") + 1, "missing section 'rotation'");
}

TEST(CorrParse, RejectsTruncatedFiles) {
    const int n = static_cast<int>(lines.size());
    std::vector<std::string> a(lines.begin(), lines.begin() + n / 2);  // inside the IT
    expectReject(join(a), n / 2, "truncated at the end of the file: section 'it'");  // the last line, not one past it
    a.assign(lines.begin(), lines.end() - 1);  // no 'end corrections'
    expectReject(join(a), n - 1, "truncated at the end of the file: no 'end corrections'");
    // Cut in the middle of a line (no newline at the end either).
    const std::string cut = text.substr(0, text.find("begin model") + 7);
    expectReject(cut, find(lines, "begin model") + 1, "unknown section 'm'");
    std::vector<std::string> m = lines;
    int i = find(m, "end pitch");
    m.erase(m.begin() + i);
    expectReject(join(m), i + 1, "inside section 'pitch'");
}

TEST(CorrParse, RejectsTrailingTextAndControlCharacters) {
    std::vector<std::string> a = lines;
    a.push_back("begin ot");
    expectReject(join(a), static_cast<int>(a.size()), "after 'end corrections'");
    a = lines;
    int i = find(a, "hy_arcsec");
    a[i] += '\x01';
    expectReject(join(a), i + 1, "control character");
    std::string nul = text;
    nul[text.find("hy_arcsec")] = '\0';
    expectReject(nul, i + 1, "NUL byte at column");
    std::string longer = text;  // one line over the 4096-byte cap, named by its line
    longer.insert(text.find("hy_arcsec"), std::string(5000, ' '));
    expectReject(longer, i + 1, "line of 5");
    std::string big(kMaxFileBytes + 1, ' ');  // over the size cap: refused before any parsing
    expectReject(big, 1, "over the 96000000-byte limit");
}

TEST(CorrParse, NoAllocation) {
    CorrectionSet& out = destination();
    ParseError err;
    testsupport::AllocationScope scope;
    CHECK(parseCorrectionSet(text.data(), text.size(), out, err));
    LONGS_EQUAL(0, static_cast<long>(scope.count()));
}

TEST_GROUP(CorrBuffer) {
    std::string text = corrtest::formatted(corrtest::richSet());
    std::string with(const char* label) {
        std::string t = text;
        const std::size_t p = t.find("label ");
        const std::size_t e = t.find('\n', p);
        return t.replace(p, e - p, std::string("label ") + label);
    }
};

TEST(CorrBuffer, SwapsOnlyBetweenTicks) {
    static CorrectionBuffer buf;
    const unsigned g0 = buf.generation();
    ParseError err;
    const std::string a = with("A");
    CHECK(buf.load(a.data(), a.size(), err));
    STRCMP_EQUAL("", buf.active().label);  // not yet: the loop has not swapped
    const std::string b = with("B");
    CHECK_FALSE(buf.load(b.data(), b.size(), err));  // refused while a swap is pending
    CHECK(buf.swapIfPending());
    STRCMP_EQUAL("A", buf.active().label);
    LONGS_EQUAL(g0 + 1, buf.generation());
    CHECK_FALSE(buf.swapIfPending());
    // A bad file publishes nothing and leaves the active set alone.
    CHECK_FALSE(buf.load("begin corrections 1\n", 20, err));
    CHECK_FALSE(buf.swapIfPending());
    STRCMP_EQUAL("A", buf.active().label);
    CHECK(buf.load(b.data(), b.size(), err));
    CHECK(buf.swapIfPending());
    STRCMP_EQUAL("B", buf.active().label);
}

// A loader thread and a loop thread: the loop only ever sees whole sets (label and OT tilt agree).
TEST(CorrBuffer, ConcurrentLoaderAndLoop) {
    static CorrectionBuffer buf;
    std::string texts[2];
    for (int k = 0; k < 2; ++k) {
        texts[k] = with(k ? "one" : "zero");
        const std::size_t p = texts[k].find("hx_arcsec ");
        texts[k].replace(p, texts[k].find('\n', p) - p, k ? "hx_arcsec 111" : "hx_arcsec 222");
    }
    std::atomic<bool> stop{false};
    std::atomic<int> loads{0};
    std::thread loader([&] {
        ParseError err;
        for (int n = 0; n < 40 && !stop.load(); ) {
            const std::string& t = texts[n % 2];
            if (buf.load(t.data(), t.size(), err)) ++n, ++loads;
            else std::this_thread::yield();
        }
    });
    int swaps = 0, bad = 0;
    for (long tick = 0; tick < 100000000L; ++tick) {
        if (buf.swapIfPending()) ++swaps;
        const CorrectionSet& s = buf.active();
        if (s.label[0] == 'o' && std::fabs(s.telescope.ot.hx / kin::kArcsec - 111) > 1e-9) ++bad;
        if (s.label[0] == 'z' && std::fabs(s.telescope.ot.hx / kin::kArcsec - 222) > 1e-9) ++bad;
        if (loads.load() == 40 && swaps == 40) break;
    }
    stop = true;
    loader.join();
    LONGS_EQUAL(0, bad);
    LONGS_EQUAL(40, loads.load());
    LONGS_EQUAL(40, swaps);
}
