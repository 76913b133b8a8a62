// fw::IersFile: the configured finals2000A file read the bounded way (a regular file of at most
// fw::EopTable::kMaxBytes, read in 64 KiB pieces through the bounded line check) into one of two
// tables, at boot and again when the file changes (size, modification time or inode), off the loop:
// a bad new file leaves the table in use as it was.
#pragma once
#include <cstddef>
#include <cstdint>
#include "firmware/iers.hpp"

namespace fw {

class IersFile {
public:
    enum class Poll : std::uint8_t { Unchanged, Loaded, Missing, Failed };
    static constexpr std::size_t kChunk = 65536;

    // path: nullptr (no IERS file) or the file; kept by pointer.
    void setPath(const char* path) { m_path = path; }
    const char* path() const { return m_path; }
    // Reads the file if it changed since the last call (the first call always reads): Loaded (the
    // new table in use), Missing (no such file: the table in use stays), Failed ("FILE:LINE: reason"
    // or "FILE: reason" in msg, the table in use stays), Unchanged. msg: at least kErrorBytes.
    Poll poll(char* msg);
    const EopTable& table() const { return *m_active; }
    bool loaded() const { return m_active->size() > 0; }
    std::uint32_t loads() const { return m_loads; }

private:
    bool read(EopTable& into, char* msg);
    const char* m_path = nullptr;
    EopTable m_tables[2];
    EopTable* m_active = &m_tables[0];
    char m_buf[kChunk];
    bool m_seen = false;
    std::int64_t m_size = -1, m_mtime_ns = 0;
    std::uint64_t m_ino = 0;
    std::uint32_t m_loads = 0;
};

}  // namespace fw
