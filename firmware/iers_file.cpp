#include "firmware/iers_file.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "hal/text_file.hpp"

namespace fw {

IersFile::Poll IersFile::poll(char* msg) {
    msg[0] = '\0';
    if (!m_path) return Poll::Unchanged;
    struct stat st;
    if (stat(m_path, &st) != 0) {
        const bool was = m_seen || m_size != -2;
        m_size = -2;  // missing: noticed once, then read again when it appears
        m_seen = false;
        std::snprintf(msg, EopTable::kErrorBytes, "%s: %s", m_path, std::strerror(errno));
        return was ? Poll::Missing : Poll::Unchanged;
    }
    const std::int64_t mtime = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
    if (m_seen && st.st_size == m_size && mtime == m_mtime_ns && st.st_ino == m_ino) return Poll::Unchanged;
    m_seen = true;
    m_size = st.st_size;
    m_mtime_ns = mtime;
    m_ino = st.st_ino;
    hal::RegularFile f;
    char why[hal::kFileReasonBytes] = {};
    if (!f.open(m_path, EopTable::kMaxBytes, why) || !f.readAll(m_text, why)) {
        std::snprintf(msg, EopTable::kErrorBytes, "%s: %s", m_path, why);
        return Poll::Failed;
    }
    const std::size_t n = f.size();
    f.close();
    EopTable* next = m_active == &m_tables[0] ? &m_tables[1] : &m_tables[0];
    if (!next->parse(m_text, n, m_path, msg)) return Poll::Failed;
    m_active = next;
    ++m_loads;
    std::snprintf(msg, EopTable::kErrorBytes, "%s: %zu days, MJD %d to %d, observed to MJD %d", m_path, next->size(),
                  next->firstMjd(), next->lastMjd(), next->lastObservedMjd());
    return Poll::Loaded;
}

}  // namespace fw
