#include "host-sim/sim/text_file.hpp"

#include "hal/text_file.hpp"
#include "textio/text_check.hpp"

namespace sim {

bool readTextFile(const std::string& path, const TextLimits& limits, std::string& text, std::string& err) {
    hal::RegularFile f;
    char why[hal::kFileReasonBytes] = {};
    if (!f.open(path.c_str(), limits.max_bytes, why)) {
        err = path + ": " + why;
        return false;
    }
    std::string buf(f.size(), '\0');
    if (!f.readAll(&buf[0], why)) {
        err = path + ": " + why;
        return false;
    }
    textio::TextError te;
    if (!textio::checkText(buf.data(), buf.size(), limits.max_bytes, limits.max_line, te)) {
        err = path + ":" + std::to_string(te.line) + ": " + te.reason;
        return false;
    }
    text.swap(buf);
    return true;
}

}  // namespace sim
