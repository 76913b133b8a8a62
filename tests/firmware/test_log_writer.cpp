// fw::LogWriter and fw::RotatingFile in a temporary directory: size-bounded rotation (never more
// than the configured files, none over max_bytes, the newest records kept in order), records the
// writer could not keep up with dropped and counted (never waited for), event lines stamped with the
// clock's UTC, and the IERS file re-read when it changes and handed to the loop.
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>
#include "CppUTest/TestHarness.h"
#include "firmware/log_writer.hpp"
#include "tests/fakes/fake_clock.hpp"

using namespace fw;

namespace {
struct TempDir {
    char path[64];
    TempDir() {
        std::snprintf(path, sizeof path, "/tmp/hexacu_logtest_XXXXXX");
        CHECK(mkdtemp(path) != nullptr);
    }
    ~TempDir() {
        if (DIR* d = opendir(path)) {
            while (dirent* e = readdir(d))
                if (e->d_name[0] != '.') (void)std::remove((std::string(path) + "/" + e->d_name).c_str());
            closedir(d);
        }
        (void)rmdir(path);
    }
    std::string file(const char* name) const { return std::string(path) + "/" + name; }
};
std::vector<std::string> readLines(const std::string& path) {
    std::ifstream in(path);
    std::vector<std::string> out;
    std::string l;
    while (std::getline(in, l)) out.push_back(l);
    return out;
}
long fileSize(const std::string& path) {
    struct stat st;
    return stat(path.c_str(), &st) == 0 ? static_cast<long>(st.st_size) : -1;
}
}  // namespace

TEST_GROUP(FwLogWriter){};

// 200 records of 100 bytes into files of 4096 bytes, 3 kept: NAME, NAME.1, NAME.2, each at most
// 4096 bytes; the oldest are gone; what is kept is the newest records in order.
TEST(FwLogWriter, RotationKeepsTheNewestWithinFilesAndBytes) {
    TempDir d;
    RotatingFile f;
    char why[200] = {};
    CHECK_TEXT(f.open(d.path, "x.log", 4096, 3, why, sizeof why), why);
    for (int i = 0; i < 200; ++i) {
        char line[101];
        std::snprintf(line, sizeof line, "%-98d\n", i);  // 99 bytes
        CHECK(f.write(line, 99, i % 50 == 0));
    }
    CHECK_EQUAL(0u, f.errors());
    CHECK(f.rotations() >= 4);
    CHECK(fileSize(d.file("x.log")) <= 4096);
    CHECK(fileSize(d.file("x.log.1")) <= 4096 && fileSize(d.file("x.log.1")) > 4000);
    CHECK(fileSize(d.file("x.log.2")) <= 4096 && fileSize(d.file("x.log.2")) > 4000);
    CHECK_EQUAL(-1, fileSize(d.file("x.log.3")));  // never more than 3 files
    std::vector<std::string> all = readLines(d.file("x.log.2"));
    for (const char* n : {"x.log.1", "x.log"})
        for (const std::string& l : readLines(d.file(n))) all.push_back(l);
    CHECK_EQUAL(199, std::atoi(all.back().c_str()));
    for (std::size_t k = 1; k < all.size(); ++k)
        CHECK_EQUAL(std::atoi(all[k - 1].c_str()) + 1, std::atoi(all[k].c_str()));  // in order, none lost
    CHECK_EQUAL(41u, readLines(d.file("x.log.1")).size());  // 41 records of 99 bytes fit in 4096
    CHECK_EQUAL(41u, readLines(d.file("x.log.2")).size());
    CHECK_EQUAL(200u - 41u * static_cast<unsigned>(f.rotations()), readLines(d.file("x.log")).size());
}

TEST(FwLogWriter, SettingsAreRangeChecked) {
    char why[200] = {};
    LogSettings s;
    CHECK(s.valid(why, sizeof why));
    s.max_bytes = 100;
    CHECK_FALSE(s.valid(why, sizeof why));
    STRCMP_CONTAINS("log size 100 bytes", why);
    s = LogSettings();
    s.files = 1;
    CHECK_FALSE(s.valid(why, sizeof why));
    STRCMP_CONTAINS("log files 1", why);
    EventLog ev("t: ");
    LogWriter w(ev);
    s = LogSettings();
    s.dir = "/nonexistent/dir";
    CHECK_FALSE(w.open(s, why, sizeof why));
    STRCMP_CONTAINS("/nonexistent/dir", why);
}

// The loop pushes faster than nobody drains: the rings drop and count, push never blocks; what
// was taken is written once drained, with the clock's UTC on every event line.
TEST(FwLogWriter, FullRingsDropAndCountNeverWait) {
    TempDir d;
    EventLog ev("t: ");
    fakes::FakeClock clock;
    clock.utc_offset_ns = 1797282007184824000LL;  // 2026-12-14T21:00:07.184824Z
    ev.setClock(&clock);
    LogWriter w(ev);
    LogSettings s;
    s.dir = d.path;
    char why[200] = {};
    CHECK_TEXT(w.open(s, why, sizeof why), why);
    ev.setSink(&w);
    tcs::StatusSnapshot snap;
    for (int i = 0; i < static_cast<int>(LogWriter::kTelemetry) + 10; ++i) {
        snap.rec.tick = static_cast<std::uint32_t>(i + 1);
        w.pushTelemetry(snap);
    }
    for (int i = 0; i < static_cast<int>(EventLog::kLines) + 7; ++i) ev.post(EventLog::Stream::File, "event %d", i);
    CHECK_EQUAL(10u, w.telemetryDropped());
    CHECK_EQUAL(17u, w.dropped());
    w.drainOnce();
    const std::vector<std::string> t = readLines(d.file("telemetry.log"));
    CHECK_EQUAL(LogWriter::kTelemetry, t.size());
    STRCMP_CONTAINS(" tick=1 ", t.front().c_str());
    STRCMP_CONTAINS(" log_drop=", t.front().c_str());
    const std::vector<std::string> e = readLines(d.file("events.log"));
    CHECK_EQUAL(EventLog::kLines, e.size());
    STRCMP_EQUAL("2026-12-14T21:00:07.184824Z event 0", e.front().c_str());
    // Room again after the drain: nothing more is dropped.
    w.pushTelemetry(snap);
    ev.postDurable(EventLog::Stream::File, "fault");
    w.drainOnce();
    CHECK_EQUAL(17u, w.dropped());
    CHECK_EQUAL(LogWriter::kTelemetry + 1, readLines(d.file("telemetry.log")).size());
    STRCMP_CONTAINS(" fault", readLines(d.file("events.log")).back().c_str());
}

// The IERS file changes on disk: the writer's thread (here its passes) reads it again and hands the
// new rows over; a bad new file leaves the rows in use and says so in the event log.
TEST(FwLogWriter, RereadsTheIersFileWhenItChanges) {
    TempDir d;
    const std::string iers = d.file("finals2000A.all");
    auto copy = [&](const char* from) {
        std::ifstream in(from);
        std::stringstream ss;
        ss << in.rdbuf();
        std::ofstream out(iers + ".new");
        out << ss.str();
        out.close();
        CHECK_EQUAL(0, std::rename((iers + ".new").c_str(), iers.c_str()));  // replaced whole, as a download does
    };
    copy("tests/data/iers/finals2000A_2016-11_2017-02.txt");
    std::unique_ptr<IersFile> f(new IersFile);
    f->setPath(iers.c_str());
    char msg[EopTable::kErrorBytes];
    CHECK(f->poll(msg) == IersFile::Poll::Loaded);
    EventLog ev("t: ");
    LogWriter w(ev);
    LogSettings s;
    s.dir = d.path;
    char why[200] = {};
    CHECK_TEXT(w.open(s, why, sizeof why), why);
    ev.setSink(&w);
    EopFeed feed;
    fakes::FakeClock clock;
    clock.utc_offset_ns = static_cast<std::int64_t>((58080.5 - 40587.0) * 86400e9);  // 2017-11-23 12:00
    w.attachIers(f.get(), &feed, &clock);
    EopWindow win;
    CHECK(feed.read(win));  // published at once: the old file's last days (stale for this date)
    CHECK(win.at(clock.utcNs()).state == EopState::Stale);
    copy("tests/data/iers/finals2000A_2017-10_2018-01.txt");
    for (int i = 0; i < 51; ++i) w.drainOnce();  // the file is looked at once a second (50 passes)
    CHECK(feed.read(win));
    CHECK(win.at(clock.utcNs()).state == EopState::Predicted);
    CHECK_EQUAL(2u, f->loads());
    {
        std::ofstream bad(iers + ".new");
        bad << "not a finals line\n";
    }
    CHECK_EQUAL(0, std::rename((iers + ".new").c_str(), iers.c_str()));
    for (int i = 0; i < 50; ++i) w.drainOnce();
    CHECK_EQUAL(2u, f->loads());
    CHECK(f->table().lastMjd() == 58124);  // the table in use stays
    STRCMP_CONTAINS("finals2000A.all:1: not a finals2000A line", readLines(d.file("events.log")).back().c_str());
}
