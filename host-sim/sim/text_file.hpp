// The host programs' bounded text-file reader: hal::RegularFile (regular files only, size cap before
// reading) plus textio::checkText (NUL bytes, overlong lines, each with its line), into a string that
// the parsers take as a buffer. Every file hexsim and hextool read goes through it.
#pragma once
#include <cstddef>
#include <string>

#include "corrections/correction_set.hpp"
#include "kinematics/geometry.hpp"

namespace sim {

struct TextLimits {
    std::size_t max_bytes;  // whole file
    std::size_t max_line;   // one line, without its '\n'
};

// Each file kind's limits (the parsers check the same on their buffers).
constexpr TextLimits kCorrectionFileLimits{corr::kMaxFileBytes, corr::kMaxLineBytes};
constexpr TextLimits kGeometryFileLimits{kin::kMaxGeometryFileBytes, kin::kMaxGeometryLineBytes};
constexpr TextLimits kSmallTextLimits{1000000, 4096};  // pointing error models, configuration

// False with "PATH: reason" (cannot open, not a regular file, too big) or "PATH:LINE: reason" (NUL
// byte, overlong line) in `err`; `text` is unchanged on error.
bool readTextFile(const std::string& path, const TextLimits& limits, std::string& text, std::string& err);

}  // namespace sim
