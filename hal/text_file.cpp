#include "hal/text_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace hal {

RegularFile::~RegularFile() { close(); }

void RegularFile::close() {
    if (m_fd >= 0) ::close(m_fd);
    m_fd = -1;
    m_size = 0;
}

bool RegularFile::open(const char* path, std::size_t max_bytes, char* why) {
    close();
    const int fd = ::open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) {
        std::snprintf(why, kFileReasonBytes, "cannot open: %s", std::strerror(errno));
        return false;
    }
    struct stat st{};
    if (::fstat(fd, &st) != 0) {
        std::snprintf(why, kFileReasonBytes, "cannot stat: %s", std::strerror(errno));
        ::close(fd);
        return false;
    }
    if (!S_ISREG(st.st_mode)) {
        const char* what = S_ISDIR(st.st_mode)    ? "a directory"
                           : S_ISFIFO(st.st_mode) ? "a FIFO"
                           : S_ISCHR(st.st_mode)  ? "a character device"
                           : S_ISBLK(st.st_mode)  ? "a block device"
                           : S_ISSOCK(st.st_mode) ? "a socket"
                                                  : "not a regular file";
        std::snprintf(why, kFileReasonBytes, "%s, not a regular file", what);
        ::close(fd);
        return false;
    }
    const unsigned long long size = static_cast<unsigned long long>(st.st_size);
    if (size > max_bytes) {
        std::snprintf(why, kFileReasonBytes, "file of %llu bytes is over the %zu-byte limit", size, max_bytes);
        ::close(fd);
        return false;
    }
    m_fd = fd;
    m_size = static_cast<std::size_t>(size);
    m_read = 0;
    return true;
}

bool RegularFile::readSome(char* buf, std::size_t cap, std::size_t& got, char* why) {
    got = 0;
    if (m_fd < 0) {
        std::snprintf(why, kFileReasonBytes, "not open");
        return false;
    }
    ssize_t n;
    do n = ::read(m_fd, buf, cap); while (n < 0 && errno == EINTR);
    if (n < 0) {
        std::snprintf(why, kFileReasonBytes, "cannot read: %s", std::strerror(errno));
        return false;
    }
    m_read += static_cast<std::size_t>(n);
    if (m_read > m_size) {
        std::snprintf(why, kFileReasonBytes, "file grew while read (over %zu bytes)", m_size);
        return false;
    }
    got = static_cast<std::size_t>(n);
    return true;
}

bool RegularFile::readAll(char* buf, char* why) {
    if (m_fd < 0) {
        std::snprintf(why, kFileReasonBytes, "not open");
        return false;
    }
    std::size_t got = 0;
    while (got < m_size) {
        const ssize_t n = ::read(m_fd, buf + got, m_size - got);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            std::snprintf(why, kFileReasonBytes, "cannot read: %s", std::strerror(errno));
            return false;
        }
        if (n == 0) {
            std::snprintf(why, kFileReasonBytes, "file shrank while read (%zu of %zu bytes)", got, m_size);
            return false;
        }
        got += static_cast<std::size_t>(n);
    }
    char extra;
    ssize_t n;
    do n = ::read(m_fd, &extra, 1); while (n < 0 && errno == EINTR);
    if (n > 0) {
        std::snprintf(why, kFileReasonBytes, "file grew while read (over %zu bytes)", m_size);
        return false;
    }
    return true;
}

}  // namespace hal
