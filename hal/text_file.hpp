// Opening a file the bounded way (the file half of the bounded reader; textio/text_check.hpp checks
// the bytes): read-only without blocking (a FIFO or a device does not stall the open), regular files
// only, the size checked against a cap before anything is read, then exactly that many bytes into the
// caller's buffer. No heap.
#pragma once
#include <cstddef>

namespace hal {

constexpr std::size_t kFileReasonBytes = 160;

class RegularFile {
public:
    RegularFile() = default;
    ~RegularFile();
    RegularFile(const RegularFile&) = delete;
    RegularFile& operator=(const RegularFile&) = delete;

    // Opens `path` (symbolic links followed); false with the reason in `why` (kFileReasonBytes) when it
    // cannot be opened, is not a regular file (directory, FIFO, device, socket) or has more than
    // max_bytes bytes.
    bool open(const char* path, std::size_t max_bytes, char* why);
    std::size_t size() const { return m_size; }
    // Reads the whole file (size() bytes) into buf (at least size() bytes); false when it cannot be read
    // or its size changed since open().
    bool readAll(char* buf, char* why);
    // Reads the next at most cap bytes into buf (got = 0 at the end); false when it cannot be read or
    // the file grew past the size of open(). For readers that go through a large file in pieces.
    bool readSome(char* buf, std::size_t cap, std::size_t& got, char* why);
    void close();

private:
    int m_fd = -1;
    std::size_t m_size = 0;
    std::size_t m_read = 0;  // by readSome
};

}  // namespace hal
