#include "firmware/corr_loader.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "firmware/rt_thread.hpp"
#include "hal/text_file.hpp"

namespace fw {
namespace {

bool errLine(char* reply, std::size_t cap, tcs::ErrCode code, const char* why) {
    tcs::formatError(reply, cap, code, why);
    return false;
}

// Below the loop: SCHED_OTHER (the loop may run SCHED_FIFO and a new thread inherits it) at nice 10.
void lowerPriority() {
    sched_param sp{};
    sp.sched_priority = 0;
    (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);  // already SCHED_OTHER when the loop is not real-time
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);  // a lower priority only; failing leaves it at the loop's
}

void copy(char* dst, std::size_t cap, const char* src) { std::snprintf(dst, cap, "%s", src ? src : ""); }

// The folder of `path` ("." when it has none) into out.
void dirOf(const char* path, char* out, std::size_t cap) {
    copy(out, cap, path);
    char* slash = std::strrchr(out, '/');
    if (!slash) copy(out, cap, ".");
    else if (slash == out) out[1] = '\0';
    else *slash = '\0';
}

}  // namespace

CorrLoader::CorrLoader(corr::CorrectionBuffer& buffer, char* text, std::size_t cap)
    : m_buffer(buffer), m_text(text), m_cap(cap) {
    // A bounded stack: the worker's deepest path is the set parser (about 11 KB, make stack-report).
    pthread_attr_t attr;
    int rc = pthread_attr_init(&attr);
    if (rc == 0) rc = pthread_attr_setstacksize(&attr, kHelperStack);
    if (rc == 0) rc = pthread_create(&m_thread, &attr, &CorrLoader::workerMain, this);
    (void)pthread_attr_destroy(&attr);  // cannot fail on an initialised attr (glibc)
    m_running = rc == 0;
    if (!m_running) std::snprintf(m_no_worker, sizeof m_no_worker, "no worker thread (%s)", std::strerror(rc));
}

CorrLoader::~CorrLoader() {
    if (!m_running) return;
    {
        std::lock_guard<std::mutex> lk(m_mutex);
        m_quit = true;
    }
    m_wake.notify_one();
    (void)pthread_join(m_thread, nullptr);  // joinable: created by the constructor, joined only here
}

void* CorrLoader::workerMain(void* self) {
    static_cast<CorrLoader*>(self)->run();
    return nullptr;
}

bool CorrLoader::setDirectory(const char* dir, char* why, std::size_t cap) {
    if (!dir || !*dir) { m_dir[0] = '\0'; return true; }
    char real[kCorrPathBytes];
    if (!::realpath(dir, real)) {
        std::snprintf(why, cap, "set directory '%s': %s", dir, std::strerror(errno));
        return false;
    }
    struct stat st{};
    if (::stat(real, &st) != 0 || !S_ISDIR(st.st_mode)) {
        std::snprintf(why, cap, "set directory '%s' is not a directory", dir);
        return false;
    }
    copy(m_dir, sizeof m_dir, real);
    const std::size_t n = std::strlen(m_dir);
    if (n > 1 && m_dir[n - 1] == '/') m_dir[n - 1] = '\0';
    return true;
}

void CorrLoader::setStateFile(const char* path) { copy(m_state, sizeof m_state, path); }

bool CorrLoader::start(const char* path, char* reply, std::size_t cap) {
    if (!m_running) return errLine(reply, cap, tcs::ErrCode::NotAvailable, m_no_worker);
    if (m_busy.load(std::memory_order_acquire))
        return errLine(reply, cap, tcs::ErrCode::Busy, "CORR LOAD: a set is loading; retry when it has been answered");
    {
        std::lock_guard<std::mutex> lk(m_mutex);  // uncontended: the worker holds it only to take a job
        copy(m_path, sizeof m_path, path);
        m_job = true;
    }
    m_busy.store(true, std::memory_order_release);
    m_wake.notify_one();
    return true;
}

bool CorrLoader::done(char* reply, std::size_t cap) {
    if (!m_finished.load(std::memory_order_acquire)) return false;
    copy(reply, cap, m_reply);
    m_finished.store(false, std::memory_order_relaxed);
    m_busy.store(false, std::memory_order_release);
    return true;
}

bool CorrLoader::readAndPublish(const char* real, int& line, char* why, std::size_t cap) {
    line = 0;
    hal::RegularFile f;
    char fwhy[hal::kFileReasonBytes] = {};
    if (!f.open(real, m_cap, fwhy) || !f.readAll(m_text, fwhy)) {
        copy(why, cap, fwhy);
        return false;
    }
    const std::size_t size = f.size();
    f.close();
    corr::ParseError err;
    if (!m_buffer.load(m_text, size, err)) {
        line = err.line;
        copy(why, cap, err.line == 0 && !err.reason[0] ? "a set is still waiting for its swap" : err.reason);
        return false;
    }
    copy(m_active, sizeof m_active, real);
    return true;
}

bool CorrLoader::writeState(const char* real, char* why, std::size_t cap) {
    if (!m_state[0]) return true;
    char tmp[kCorrPathBytes + 8];
    std::snprintf(tmp, sizeof tmp, "%s.tmp", m_state);
    const int fd = ::open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        std::snprintf(why, cap, "cannot write '%s': %s", tmp, std::strerror(errno));
        return false;
    }
    char line[kCorrPathBytes + 2];
    const int n = std::snprintf(line, sizeof line, "%s\n", real);
    const bool ok = n > 0 && ::write(fd, line, static_cast<std::size_t>(n)) == n && ::fsync(fd) == 0;
    const int e = errno;
    const bool closed = ::close(fd) == 0;
    if (!ok || !closed || ::rename(tmp, m_state) != 0) {
        std::snprintf(why, cap, "cannot write '%s': %s", m_state, std::strerror(ok && closed ? errno : e));
        (void)::unlink(tmp);  // best effort: the state file itself is untouched
        return false;
    }
    char dir[kCorrPathBytes];
    dirOf(m_state, dir, sizeof dir);
    const int dfd = ::open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {  // the rename itself on disk
        (void)::fsync(dfd);  // a directory that cannot be synced still holds the renamed file
        (void)::close(dfd);
    }
    return true;
}

bool CorrLoader::loadNow(const char* path, char* reply, std::size_t cap) {
    using tcs::ErrCode;
    char shown[101];
    copy(shown, sizeof shown, path);
    char why[800];
    if (!m_dir[0])
        return errLine(reply, cap, ErrCode::NotAvailable,
                       "CORR LOAD: no set directory configured (set_dir in the configuration, hexsim serve --set-dir DIR)");
    char full[2 * kCorrPathBytes + 2];
    if (path[0] == '/') copy(full, sizeof full, path);
    else std::snprintf(full, sizeof full, "%s/%s", m_dir, path);
    char real[kCorrPathBytes];
    if (!::realpath(full, real)) {
        std::snprintf(why, sizeof why, "CORR LOAD: cannot read '%s': %s", shown, std::strerror(errno));
        return errLine(reply, cap, ErrCode::Rejected, why);
    }
    const std::size_t nd = std::strlen(m_dir);
    if (std::strncmp(real, m_dir, nd) != 0 || real[nd] != '/') {
        std::snprintf(why, sizeof why, "CORR LOAD: '%s' is outside the set directory", shown);
        return errLine(reply, cap, ErrCode::Rejected, why);
    }
    int line = 0;
    char reason[300];
    if (!readAndPublish(real, line, reason, sizeof reason)) {
        if (line > 0) std::snprintf(why, sizeof why, "CORR LOAD: line %d: %s", line, reason);
        else std::snprintf(why, sizeof why, "CORR LOAD: '%s': %s", shown, reason);
        return errLine(reply, cap, ErrCode::Rejected, why);
    }
    if (!writeState(real, reason, sizeof reason)) {
        // The set is in force; only its recall at a restart is lost: said in the reply.
        std::snprintf(reply, cap, "OK CORR LOAD %.150s (not kept for a restart: %.200s)\r\n", path, reason);
        return true;
    }
    std::snprintf(reply, cap, "OK CORR LOAD %.150s\r\n", path);
    return true;
}

bool CorrLoader::loadFile(const char* path, char* why, std::size_t cap) {
    int line = 0;
    char reason[300];
    if (!readAndPublish(path, line, reason, sizeof reason)) {
        std::snprintf(why, cap, "%s:%d: %s", path, line, reason);
        return false;
    }
    char real[kCorrPathBytes];
    if (::realpath(path, real)) copy(m_active, sizeof m_active, real);
    return true;
}

int CorrLoader::loadActive(char* why, std::size_t cap) {
    if (!m_state[0]) return 0;
    struct stat st{};
    if (::stat(m_state, &st) != 0 && errno == ENOENT) return 0;
    hal::RegularFile f;
    char fwhy[hal::kFileReasonBytes] = {};
    char text[kCorrPathBytes + 2] = {};
    if (!f.open(m_state, sizeof text - 1, fwhy) || !f.readAll(text, fwhy)) {
        std::snprintf(why, cap, "%s:0: %s", m_state, fwhy);
        return -1;
    }
    const std::size_t n = f.size();
    f.close();
    text[n] = '\0';
    if (n == 0 || text[n - 1] != '\n' || std::memchr(text, '\0', n) || std::strchr(text, '\n') != text + n - 1) {
        std::snprintf(why, cap, "%s:1: not one path and a newline", m_state);
        return -1;
    }
    text[n - 1] = '\0';
    char reply[tcs::kMaxReply];
    if (!loadNow(text, reply, sizeof reply)) {
        std::snprintf(why, cap, "%s:1: the active set '%s': %s", m_state, text, reply + (std::strncmp(reply, "ERR ", 4) ? 0 : 7));
        const std::size_t w = std::strlen(why);
        if (w >= 2 && why[w - 2] == '\r') why[w - 2] = '\0';
        return -1;
    }
    return 1;
}

void CorrLoader::run() {
    lowerPriority();
    std::unique_lock<std::mutex> lk(m_mutex);
    while (true) {
        m_wake.wait(lk, [this] { return m_job || m_quit; });
        if (m_quit) return;
        char path[kCorrPathBytes];
        copy(path, sizeof path, m_path);
        m_job = false;
        lk.unlock();
        (void)loadNow(path, m_reply, sizeof m_reply);  // the reply says accepted or not
        m_finished.store(true, std::memory_order_release);
        lk.lock();
    }
}

}  // namespace fw
