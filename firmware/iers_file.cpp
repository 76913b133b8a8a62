#include "firmware/iers_file.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "hal/text_file.hpp"
#include "textio/text_check.hpp"

namespace fw {

// The file in pieces of whole lines, each piece through the bounded check (textio), its lines into
// the table; a last line without '\n' counts.
bool IersFile::read(EopTable& into, char* msg) {
    hal::RegularFile f;
    char why[hal::kFileReasonBytes] = {};
    if (!f.open(m_path, EopTable::kMaxBytes, why)) {
        std::snprintf(msg, EopTable::kErrorBytes, "%s: %s", m_path, why);
        return false;
    }
    into.begin();
    std::size_t have = 0;
    int lines = 0;
    for (std::size_t pieces = 0; pieces <= EopTable::kMaxBytes / (kChunk - EopTable::kMaxLine - 1) + 1; ++pieces) {
        std::size_t got = 0;
        if (!f.readSome(m_buf + have, kChunk - have, got, why)) {
            std::snprintf(msg, EopTable::kErrorBytes, "%s: %s", m_path, why);
            return false;
        }
        const std::size_t end = have + got;
        std::size_t upto = end;  // the complete lines: up to the last '\n' (all of it at the end of the file)
        if (got > 0) {
            while (upto > 0 && m_buf[upto - 1] != '\n') --upto;
            if (upto == 0 && end > EopTable::kMaxLine) upto = end;  // no line end in a full piece: the check names it
        }
        textio::TextError te;
        if (!textio::checkText(m_buf, upto, kChunk, EopTable::kMaxLine, te)) {
            std::snprintf(msg, EopTable::kErrorBytes, "%s:%d: %s", m_path, lines + te.line, te.reason);
            return false;
        }
        textio::LineCursor cur(m_buf, upto);
        const char* l = nullptr;
        std::size_t n = 0;
        while (cur.next(l, n))
            if (!into.line(l, n, lines + cur.line(), m_path, msg)) return false;
        lines += cur.line();
        if (got == 0) return into.finish(lines, m_path, msg);
        if (end - upto > EopTable::kMaxLine) {  // the rest of a line that is already too long
            std::snprintf(msg, EopTable::kErrorBytes, "%s:%d: line longer than %zu", m_path, lines + 1, EopTable::kMaxLine);
            return false;
        }
        std::memmove(m_buf, m_buf + upto, end - upto);
        have = end - upto;
    }
    std::snprintf(msg, EopTable::kErrorBytes, "%s: more pieces than its size allows", m_path);
    return false;
}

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
    EopTable* next = m_active == &m_tables[0] ? &m_tables[1] : &m_tables[0];
    if (!read(*next, msg)) return Poll::Failed;
    m_active = next;
    ++m_loads;
    std::snprintf(msg, EopTable::kErrorBytes, "%s: %zu days, MJD %d to %d kept, observed to MJD %d", m_path,
                  next->daysRead(), next->firstMjd(), next->lastMjd(), next->lastObservedMjd());
    return Poll::Loaded;
}

}  // namespace fw
