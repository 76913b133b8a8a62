// CORR LOAD for hexsim serve: the file a TCS names is confined to the configured set directory, read
// (hal::RegularFile: regular files only, under corr::kMaxFileBytes) and parsed by a lower-priority
// worker thread into the inactive half of the CorrectionBuffer; the loop only hands the path over and
// polls for the reply, so it never touches a file and other clients are served meanwhile.
#pragma once
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <string>
#include <thread>

#include "corrections/correction_set.hpp"

namespace sim {

class CorrLoader {
public:
    explicit CorrLoader(corr::CorrectionBuffer& buffer);
    ~CorrLoader();  // waits for a load in progress (bounded by the size cap), then stops the worker
    CorrLoader(const CorrLoader&) = delete;
    CorrLoader& operator=(const CorrLoader&) = delete;

    // The only directory CORR LOAD reads from (relative paths are taken inside it; symbolic links
    // resolved before the check). Empty: CORR LOAD refused. False with the reason if it is not a
    // directory.
    bool setDirectory(const std::string& dir, std::string& why);
    const std::string& directory() const { return m_dir; }

    // Loop side, no file access: hands `path` to the worker. False with an ERR reply in `reply` when a
    // load is already in progress.
    bool start(const char* path, char* reply, std::size_t cap);
    // Loop side: true once the worker has finished, with the reply (OK or ERR) in `reply`.
    bool done(char* reply, std::size_t cap);

    // Worker side (for the tests): the whole job, synchronously. The reply as the ICD line.
    std::string loadNow(const std::string& path);

private:
    void run();

    corr::CorrectionBuffer& m_buffer;
    std::string m_dir;  // resolved, without a trailing '/'
    std::mutex m_mutex;
    std::condition_variable m_wake;
    std::string m_path;                 // guarded by m_mutex
    bool m_job = false, m_quit = false; // guarded by m_mutex
    std::atomic<bool> m_busy{false};    // a job handed over and not yet collected by done()
    std::atomic<bool> m_finished{false};
    std::string m_reply;                // written by the worker before m_finished, read after it
    std::thread m_thread;
};

}  // namespace sim
