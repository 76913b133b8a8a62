// The bounded text reader every file parser shares, over a caller-supplied buffer (no file access, no
// heap, no clock): the whole-buffer check (size cap, no NUL byte, no line over its cap, each error with
// its 1-based line) and a line cursor that numbers lines the same way. The file-opening part (regular
// files only, size cap before reading) is hal/text_file.hpp; this header is the layer below it, so
// kinematics and corrections parse through it without seeing a file.
#pragma once
#include <cstddef>
#include <cstdio>

#include "textio/number.hpp"

namespace textio {

constexpr std::size_t kReasonBytes = 160;

struct TextError {
    int line = 0;  // 1-based; for a whole-file error the last line (1 for an empty file)
    char reason[kReasonBytes] = {};
};

// Number of lines as the cursor counts them: a last line without '\n' counts; an empty buffer has none.
inline int lineCount(const char* data, std::size_t size) {
    int n = 0;
    for (std::size_t i = 0; i < size; ++i) n += data[i] == '\n';
    if (size > 0 && data[size - 1] != '\n') ++n;
    return n;
}

// The line a whole-file error names: the last one (1 when there is none).
inline int wholeFileLine(const char* data, std::size_t size) {
    const int n = lineCount(data, size);
    return n > 0 ? n : 1;
}

// size <= max_size, no NUL byte, no line longer than max_line bytes (without its '\n'). False with
// the line and the reason (the byte column for a NUL) otherwise.
inline bool checkText(const char* data, std::size_t size, std::size_t max_size, std::size_t max_line, TextError& err) {
    if (size > max_size) {
        err.line = 1;
        textio::format(err.reason, sizeof err.reason, "file of %zu bytes is over the %zu-byte limit", size, max_size);
        return false;
    }
    int line = 1;
    std::size_t start = 0;
    for (std::size_t i = 0; i <= size; ++i) {
        if (i == size || data[i] == '\n') {
            if (i - start > max_line) {
                err.line = line;
                textio::format(err.reason, sizeof err.reason, "line of %zu bytes is longer than %zu", i - start, max_line);
                return false;
            }
            ++line;
            start = i + 1;
        } else if (data[i] == '\0') {
            err.line = line;
            textio::format(err.reason, sizeof err.reason, "NUL byte at column %zu", i - start + 1);
            return false;
        }
    }
    return true;
}

// Lines of a buffer in order, without their '\n' (a '\r' before it is kept: parsers treat it as a
// blank), numbered from 1.
class LineCursor {
public:
    LineCursor(const char* data, std::size_t size) : m_data(data), m_size(data ? size : 0) {}
    bool next(const char*& line, std::size_t& len) {
        if (m_pos >= m_size) return false;
        std::size_t n = 0;
        while (m_pos + n < m_size && m_data[m_pos + n] != '\n') ++n;
        line = m_data + m_pos;
        len = n;
        m_pos += n + 1;
        ++m_line;
        return true;
    }
    int line() const { return m_line; }  // of the line next() returned last
private:
    const char* m_data;
    std::size_t m_size;
    std::size_t m_pos = 0;
    int m_line = 0;
};

}  // namespace textio
