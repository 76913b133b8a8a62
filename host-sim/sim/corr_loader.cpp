#include "host-sim/sim/corr_loader.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "firmware/tcs/icd.hpp"
#include "hal/text_file.hpp"

namespace sim {
namespace {

std::string errLine(fw::tcs::ErrCode code, const std::string& why) {
    char buf[fw::tcs::kMaxReply];
    fw::tcs::formatError(buf, sizeof buf, code, why.c_str());
    return buf;
}

// Below the loop: SCHED_OTHER (the loop may run SCHED_FIFO and a new thread inherits it) at nice 10.
void lowerPriority() {
    sched_param sp{};
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
}

}  // namespace

CorrLoader::CorrLoader(corr::CorrectionBuffer& buffer) : m_buffer(buffer), m_thread([this] { run(); }) {}

CorrLoader::~CorrLoader() {
    {
        std::lock_guard<std::mutex> lk(m_mutex);
        m_quit = true;
    }
    m_wake.notify_one();
    m_thread.join();
}

bool CorrLoader::setDirectory(const std::string& dir, std::string& why) {
    if (dir.empty()) { m_dir.clear(); return true; }
    char real[PATH_MAX];
    if (!::realpath(dir.c_str(), real)) {
        why = "--set-dir '" + dir + "': " + std::strerror(errno);
        return false;
    }
    struct stat st{};
    if (::stat(real, &st) != 0 || !S_ISDIR(st.st_mode)) {
        why = "--set-dir '" + dir + "' is not a directory";
        return false;
    }
    m_dir = real;
    if (m_dir.size() > 1 && m_dir.back() == '/') m_dir.pop_back();
    return true;
}

bool CorrLoader::start(const char* path, char* reply, std::size_t cap) {
    if (m_busy.load(std::memory_order_acquire)) {
        fw::tcs::formatError(reply, cap, fw::tcs::ErrCode::Busy, "CORR LOAD: a set is loading; retry when it has been answered");
        return false;
    }
    {
        std::lock_guard<std::mutex> lk(m_mutex);  // uncontended: the worker holds it only to take a job
        m_path = path;
        m_job = true;
    }
    m_busy.store(true, std::memory_order_release);
    m_wake.notify_one();
    return true;
}

bool CorrLoader::done(char* reply, std::size_t cap) {
    if (!m_finished.load(std::memory_order_acquire)) return false;
    std::snprintf(reply, cap, "%s", m_reply.c_str());
    m_finished.store(false, std::memory_order_relaxed);
    m_busy.store(false, std::memory_order_release);
    return true;
}

std::string CorrLoader::loadNow(const std::string& path) {
    using fw::tcs::ErrCode;
    const std::string shown = path.substr(0, 100);
    if (m_dir.empty())
        return errLine(ErrCode::NotAvailable, "CORR LOAD: no set directory configured (hexsim serve --set-dir DIR)");
    const std::string full = !path.empty() && path[0] == '/' ? path : m_dir + "/" + path;
    char real[PATH_MAX];
    if (!::realpath(full.c_str(), real))
        return errLine(ErrCode::Rejected, "CORR LOAD: cannot read '" + shown + "': " + std::strerror(errno));
    const std::string r = real;
    if (r.compare(0, m_dir.size() + 1, m_dir + "/") != 0)
        return errLine(ErrCode::Rejected, "CORR LOAD: '" + shown + "' is outside the set directory");
    hal::RegularFile f;
    char why[hal::kFileReasonBytes] = {};
    if (!f.open(real, corr::kMaxFileBytes, why))
        return errLine(ErrCode::Rejected, "CORR LOAD: '" + shown + "': " + why);
    std::string text(f.size(), '\0');
    if (!f.readAll(&text[0], why)) return errLine(ErrCode::Rejected, "CORR LOAD: '" + shown + "': " + why);
    f.close();
    corr::ParseError err;
    if (!m_buffer.load(text.data(), text.size(), err))
        return errLine(ErrCode::Rejected, "CORR LOAD: line " + std::to_string(err.line) + ": " + err.reason);
    char ok[fw::tcs::kMaxReply];
    std::snprintf(ok, sizeof ok, "OK CORR LOAD %.150s\r\n", path.c_str());
    return ok;
}

void CorrLoader::run() {
    lowerPriority();
    std::unique_lock<std::mutex> lk(m_mutex);
    while (true) {
        m_wake.wait(lk, [this] { return m_job || m_quit; });
        if (m_quit) return;
        const std::string path = m_path;
        m_job = false;
        lk.unlock();
        m_reply = loadNow(path);
        m_finished.store(true, std::memory_order_release);
        lk.lock();
    }
}

}  // namespace sim
