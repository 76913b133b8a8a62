// fw::CorrLoader: CORR LOAD on hexacu and hexsim serve. The file a TCS names is confined to the
// configured set directory, read (hal::RegularFile: regular files only, under the caller's cap) and
// parsed by a lower-priority worker thread into the inactive half of the CorrectionBuffer, which the
// servo swaps in between two ticks; the loop only hands the path over and polls for the reply, so it
// never touches a file. After each accepted set its resolved path is written to the state file
// atomically (write, fsync, rename), so that a restart comes back with it (loadActive). No heap after
// construction: the text buffer is the caller's, paths and replies are fixed arrays; the worker's stack
// is fw::kHelperStack (128 KiB, locked with the rest of the process), not the 8 MiB a default thread gets.
#pragma once
#include <atomic>
#include <climits>
#include <condition_variable>
#include <cstddef>
#include <mutex>

#include <pthread.h>

#include "corrections/correction_set.hpp"
#include "firmware/tcs/icd.hpp"

namespace fw {

constexpr std::size_t kCorrPathBytes = PATH_MAX;

class CorrLoader {
public:
    // text: the read buffer of cap bytes (the largest set accepted).
    CorrLoader(corr::CorrectionBuffer& buffer, char* text, std::size_t cap);
    ~CorrLoader();  // waits for a load in progress (bounded by the size cap), then stops the worker
    CorrLoader(const CorrLoader&) = delete;
    CorrLoader& operator=(const CorrLoader&) = delete;

    // The only directory CORR LOAD reads from (relative paths are taken inside it; symbolic links
    // resolved before the check). Empty: CORR LOAD refused. False with the reason if it is not a
    // directory. Call before the loop.
    bool setDirectory(const char* dir, char* why, std::size_t cap);
    const char* directory() const { return m_dir; }
    // Where the path of the active set is kept ("" or nullptr: nowhere). Call before the loop.
    void setStateFile(const char* path);
    const char* stateFile() const { return m_state; }

    // Loop side, no file access: hands `path` to the worker. False with an ERR reply in `reply` when a
    // load is already in progress.
    bool start(const char* path, char* reply, std::size_t cap);
    // Loop side: true once the worker has finished, with the reply (OK or ERR) in `reply`.
    bool done(char* reply, std::size_t cap);

    // Worker side (and the tests): the whole CORR LOAD job synchronously, its ICD reply in `reply`;
    // true when the set was accepted (and published).
    bool loadNow(const char* path, char* reply, std::size_t cap);

    // Before the loop: loads `path` (any regular file under the cap, not confined: the configuration
    // names it) and publishes it; false with "PATH:LINE: reason" (line 0: the file itself) in why.
    bool loadFile(const char* path, char* why, std::size_t cap);
    // Before the loop: the set the state file names, confined to the set directory as a CORR LOAD;
    // 0 when there is no state file, 1 when it was loaded, -1 with the reason in why.
    int loadActive(char* why, std::size_t cap);
    // The resolved path of the set accepted last ("" before any).
    const char* activePath() const { return m_active; }
    // The worker thread, for its placement off the loop's CPU (fw::placeHelperThread); valid only when
    // workerRunning(). Without a worker (it could not be created) CORR LOAD is refused with the reason.
    pthread_t workerHandle() const { return m_thread; }
    bool workerRunning() const { return m_running; }

private:
    static void* workerMain(void* self);
    void run();
    // Reads and parses `real` into the inactive set and publishes it; false with the line (0: the file) and reason.
    bool readAndPublish(const char* real, int& line, char* why, std::size_t cap);
    bool writeState(const char* real, char* why, std::size_t cap);

    corr::CorrectionBuffer& m_buffer;
    char* m_text;
    std::size_t m_cap;
    char m_dir[kCorrPathBytes] = {};    // resolved, without a trailing '/'
    char m_state[kCorrPathBytes] = {};
    char m_active[kCorrPathBytes] = {};
    std::mutex m_mutex;
    std::condition_variable m_wake;
    char m_path[kCorrPathBytes] = {};   // guarded by m_mutex
    bool m_job = false, m_quit = false; // guarded by m_mutex
    std::atomic<bool> m_busy{false};    // a job handed over and not yet collected by done()
    std::atomic<bool> m_finished{false};
    char m_reply[tcs::kMaxReply] = {};  // written by the worker before m_finished, read after it
    pthread_t m_thread{};
    bool m_running = false;
    char m_no_worker[64] = {};          // why there is no worker ("" when m_running)
};

}  // namespace fw
