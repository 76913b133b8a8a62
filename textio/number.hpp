// Number text for the loop code on every C library: parsing with std::from_chars and printf-style
// formatting whose floating conversions (%f %e %g, any flags, width and precision) go through
// std::to_chars. C++17 specifies both "as if by strtod/printf in the C locale", so the text is the
// printf text byte for byte; libstdc++ implements them for double without the heap (Ryu and fast_float),
// where newlib's strtod, sscanf and float printf allocate (_Balloc). The integer, character and string
// conversions are done here too (to_chars for integers), so no C library printf is called at all:
// newlib-nano's has neither floats nor long long.
#pragma once
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <system_error>

namespace textio {

// The bytes [first, last) exactly one finite decimal number: an optional '+' or '-', digits with an
// optional '.' and fraction, an optional exponent (from_chars's general format). False, `out`
// unchanged, for an empty token, anything left over (spaces included), hex, inf, nan, and a value out
// of double's range (overflow, or a non-zero number that underflows to 0; subnormals are values).
inline bool parseDouble(const char* first, const char* last, double& out) {
    if (!first || first >= last) return false;
    if (*first == '+') {
        ++first;
        if (first == last || *first == '-') return false;
    }
    double v = 0;
    const std::from_chars_result r = std::from_chars(first, last, v, std::chars_format::general);
    if (r.ec != std::errc() || r.ptr != last || !std::isfinite(v)) return false;
    out = v;
    return true;
}
inline bool parseDouble(const char* text, std::size_t len, double& out) {
    return text && parseDouble(text, text + len, out);
}
// A NUL-terminated word.
inline bool parseDouble(const char* word, double& out) { return word && parseDouble(word, std::strlen(word), out); }

// The longest number at the start of [first, last) (same grammar, no leading space): the byte after
// it, or nullptr (`out` unchanged) when none starts there or it is not finite.
inline const char* parseDoublePrefix(const char* first, const char* last, double& out) {
    if (!first || first >= last) return nullptr;
    const char* p = first;
    if (*p == '+') {
        ++p;
        if (p == last || *p == '-') return nullptr;
    }
    double v = 0;
    const std::from_chars_result r = std::from_chars(p, last, v, std::chars_format::general);
    if (r.ec != std::errc() || !std::isfinite(v)) return nullptr;
    out = v;
    return r.ptr;
}

namespace detail {

// Where formatted bytes go: a buffer with snprintf's contract (NUL-terminated, truncated, the length
// it would have had counted) or a FILE.
struct Sink {
    char* buf = nullptr;
    std::size_t cap = 0;
    std::FILE* file = nullptr;
    std::size_t total = 0;
    bool failed = false;
    void put(const char* s, std::size_t n) {
        if (file) {
            if (n && std::fwrite(s, 1, n, file) != n) failed = true;
        } else if (cap > 0 && total < cap - 1) {
            const std::size_t room = cap - 1 - total;
            std::memcpy(buf + total, s, n < room ? n : room);
        }
        total += n;
    }
    void pad(char c, std::size_t n) {
        char chunk[32];
        std::memset(chunk, c, sizeof chunk);
        while (n > 0) {
            const std::size_t k = n < sizeof chunk ? n : sizeof chunk;
            put(chunk, k);
            n -= k;
        }
    }
    void finish() {
        if (!file && cap > 0) buf[total < cap - 1 ? total : cap - 1] = '\0';
    }
};

struct Spec {
    bool left = false, plus = false, space = false, zero = false, alt = false;
    int width = -1, precision = -1;
    char length[3] = {};
    char conv = 0;
};

// One floating conversion: to_chars with printf's precision, then printf's sign, width and padding.
inline bool putFloat(Sink& out, const Spec& s, double v) {
    if (s.alt || s.length[0] == 'L') return false;  // '#' and long double: not provided
    const char c = s.conv;
    const bool upper = c == 'F' || c == 'E' || c == 'G';
    const std::chars_format fmt = (c == 'f' || c == 'F')   ? std::chars_format::fixed
                                  : (c == 'e' || c == 'E') ? std::chars_format::scientific
                                                           : std::chars_format::general;
    // %.17f of 1e308 is 327 bytes; a precision near the cap fails instead of truncating.
    char digits[400];
    const int precision = s.precision < 0 ? 6 : s.precision;
    const std::to_chars_result r = std::to_chars(digits, digits + sizeof digits, v, fmt, precision);
    if (r.ec != std::errc()) return false;
    char* first = digits;
    std::size_t n = static_cast<std::size_t>(r.ptr - digits);
    if (upper)
        for (std::size_t i = 0; i < n; ++i)
            if (first[i] >= 'a' && first[i] <= 'z') first[i] = static_cast<char>(first[i] - 'a' + 'A');
    char sign = 0;
    if (*first == '-') {
        sign = '-';
        ++first;
        --n;
    } else if (s.plus) {
        sign = '+';
    } else if (s.space) {
        sign = ' ';
    }
    const std::size_t len = n + (sign ? 1 : 0);
    const std::size_t width = s.width > 0 ? static_cast<std::size_t>(s.width) : 0;
    const std::size_t fill = width > len ? width - len : 0;
    if (s.left) {
        if (sign) out.put(&sign, 1);
        out.put(first, n);
        out.pad(' ', fill);
    } else if (s.zero && std::isfinite(v)) {
        if (sign) out.put(&sign, 1);
        out.pad('0', fill);
        out.put(first, n);
    } else {
        out.pad(' ', fill);
        if (sign) out.put(&sign, 1);
        out.put(first, n);
    }
    return true;
}

// One string conversion (%s with flags, width and precision), by hand: a string may be longer than
// any buffer here.
inline void putString(Sink& out, const Spec& s, const char* str) {
    if (!str) str = "(null)";
    std::size_t n = 0;
    if (s.precision >= 0) {
        while (n < static_cast<std::size_t>(s.precision) && str[n]) ++n;
    } else {
        n = std::strlen(str);
    }
    const std::size_t width = s.width > 0 ? static_cast<std::size_t>(s.width) : 0;
    const std::size_t fill = width > n ? width - n : 0;
    if (!s.left) out.pad(' ', fill);
    out.put(str, n);
    if (s.left) out.pad(' ', fill);
}

// A sign or prefix, zeros and digits laid out in the width as printf lays them out.
inline void putField(Sink& out, const Spec& s, const char* prefix, std::size_t zeros, const char* digits, std::size_t n,
                     bool zero_fill) {
    const std::size_t np = std::strlen(prefix);
    const std::size_t len = np + zeros + n;
    const std::size_t width = s.width > 0 ? static_cast<std::size_t>(s.width) : 0;
    const std::size_t fill = width > len ? width - len : 0;
    if (!s.left && !zero_fill) out.pad(' ', fill);
    out.put(prefix, np);
    if (!s.left && zero_fill) out.pad('0', fill);
    out.pad('0', zeros);
    out.put(digits, n);
    if (s.left) out.pad(' ', fill);
}

// One integer conversion (d i u x X o) of the value's magnitude and sign, by std::to_chars: newlib-nano's
// printf has no %lld, so the C library is not asked.
inline bool putInteger(Sink& out, const Spec& s, unsigned long long magnitude, bool negative) {
    if (s.width > 9999 || s.precision > 9999) return false;
    const char c = s.conv;
    const int base = (c == 'x' || c == 'X') ? 16 : c == 'o' ? 8 : 10;
    char digits[24];  // 22 octal digits at most
    std::size_t n = 0;
    if (!(magnitude == 0 && s.precision == 0)) {
        const std::to_chars_result r = std::to_chars(digits, digits + sizeof digits, magnitude, base);
        if (r.ec != std::errc()) return false;
        n = static_cast<std::size_t>(r.ptr - digits);
    }
    if (c == 'X')
        for (std::size_t i = 0; i < n; ++i)
            if (digits[i] >= 'a' && digits[i] <= 'f') digits[i] = static_cast<char>(digits[i] - 'a' + 'A');
    std::size_t zeros = s.precision > 0 && static_cast<std::size_t>(s.precision) > n ? static_cast<std::size_t>(s.precision) - n : 0;
    const char* prefix = "";
    if (c == 'd' || c == 'i') prefix = negative ? "-" : s.plus ? "+" : s.space ? " " : "";
    else if (s.alt && c == 'x' && magnitude != 0) prefix = "0x";
    else if (s.alt && c == 'X' && magnitude != 0) prefix = "0X";
    else if (s.alt && c == 'o' && zeros == 0 && (n == 0 || digits[0] != '0')) zeros = 1;
    putField(out, s, prefix, zeros, digits, n, s.zero && !s.left && s.precision < 0);
    return true;
}

inline bool putSigned(Sink& out, const Spec& s, std::va_list& ap) {
    const char* l = s.length;
    long long v;
    if (!std::strcmp(l, "l")) v = va_arg(ap, long);
    else if (!std::strcmp(l, "ll") || !std::strcmp(l, "j")) v = va_arg(ap, long long);
    else if (!std::strcmp(l, "z") || !std::strcmp(l, "t")) v = va_arg(ap, std::ptrdiff_t);  // the signed size_t
    else if (!std::strcmp(l, "hh")) v = static_cast<signed char>(va_arg(ap, int));
    else if (!std::strcmp(l, "h")) v = static_cast<short>(va_arg(ap, int));
    else if (!l[0]) v = va_arg(ap, int);
    else return false;
    const unsigned long long m = v < 0 ? 0ull - static_cast<unsigned long long>(v) : static_cast<unsigned long long>(v);
    return putInteger(out, s, m, v < 0);
}
inline bool putUnsigned(Sink& out, const Spec& s, std::va_list& ap) {
    const char* l = s.length;
    unsigned long long v;
    if (!std::strcmp(l, "l")) v = va_arg(ap, unsigned long);
    else if (!std::strcmp(l, "ll") || !std::strcmp(l, "j")) v = va_arg(ap, unsigned long long);
    else if (!std::strcmp(l, "z") || !std::strcmp(l, "t")) v = va_arg(ap, std::size_t);
    else if (!std::strcmp(l, "hh")) v = static_cast<unsigned char>(va_arg(ap, unsigned));
    else if (!std::strcmp(l, "h")) v = static_cast<unsigned short>(va_arg(ap, unsigned));
    else if (!l[0]) v = va_arg(ap, unsigned);
    else return false;
    return putInteger(out, s, v, false);
}

// The format walked once: literal text copied, each conversion written by the functions above. False
// on a conversion it does not provide (%a, %n, %Lf, '#' with a float, an 'h' on a float...).
inline bool run(Sink& out, const char* fmt, std::va_list& ap) {
    while (*fmt) {
        const char* lit = fmt;
        while (*fmt && *fmt != '%') ++fmt;
        if (fmt > lit) out.put(lit, static_cast<std::size_t>(fmt - lit));
        if (!*fmt) break;
        ++fmt;  // '%'
        if (*fmt == '%') {
            out.put("%", 1);
            ++fmt;
            continue;
        }
        Spec s;
        for (;; ++fmt) {
            if (*fmt == '-') s.left = true;
            else if (*fmt == '+') s.plus = true;
            else if (*fmt == ' ') s.space = true;
            else if (*fmt == '0') s.zero = true;
            else if (*fmt == '#') s.alt = true;
            else break;
        }
        if (*fmt == '*') {
            s.width = va_arg(ap, int);
            if (s.width < 0) {
                s.left = true;
                s.width = -s.width;
            }
            ++fmt;
        } else {
            for (; *fmt >= '0' && *fmt <= '9'; ++fmt) {
                if (s.width > 9999) return false;
                s.width = (s.width < 0 ? 0 : s.width * 10) + (*fmt - '0');
            }
        }
        if (*fmt == '.') {
            ++fmt;
            s.precision = 0;
            if (*fmt == '*') {
                s.precision = va_arg(ap, int);  // negative: as if none
                ++fmt;
            } else {
                for (; *fmt >= '0' && *fmt <= '9'; ++fmt) {
                    if (s.precision > 9999) return false;
                    s.precision = s.precision * 10 + (*fmt - '0');
                }
            }
        }
        std::size_t nl = 0;
        while ((*fmt == 'h' || *fmt == 'l' || *fmt == 'z' || *fmt == 'j' || *fmt == 't' || *fmt == 'L') && nl < 2)
            s.length[nl++] = *fmt++;
        s.conv = *fmt;
        if (!*fmt) return false;
        ++fmt;
        bool ok = true;
        switch (s.conv) {
        case 'f': case 'F': case 'e': case 'E': case 'g': case 'G':
            if (s.length[0] && std::strcmp(s.length, "l")) return false;  // 'l' means nothing on a float
            ok = putFloat(out, s, va_arg(ap, double));
            break;
        case 'd': case 'i': ok = putSigned(out, s, ap); break;
        case 'u': case 'x': case 'X': case 'o': ok = putUnsigned(out, s, ap); break;
        case 'c': {
            if (s.length[0]) return false;
            const char ch = static_cast<char>(va_arg(ap, int));
            putField(out, s, "", 0, &ch, 1, false);
            break;
        }
        case 's':
            if (s.length[0]) return false;
            putString(out, s, va_arg(ap, const char*));
            break;
        default: return false;  // %a %A %p %n and unknown ones
        }
        if (!ok) return false;
    }
    return !out.failed;
}

inline int result(Sink& out, bool ok) {
    out.finish();
    if (!ok) return -1;
    return out.total > 0x7fffffff ? -1 : static_cast<int>(out.total);
}

}  // namespace detail

// std::vsnprintf's contract (buf NUL-terminated, truncated at cap - 1 bytes, the untruncated length
// returned; -1 for a conversion not provided, with buf holding what came before it).
inline int vformat(char* buf, std::size_t cap, const char* fmt, std::va_list ap) {
    detail::Sink out;
    out.buf = buf;
    out.cap = buf ? cap : 0;
    std::va_list aq;
    va_copy(aq, ap);
    const bool ok = detail::run(out, fmt, aq);
    va_end(aq);
    return detail::result(out, ok);
}
// std::snprintf's contract, as vformat; the compiler checks the arguments against the format.
__attribute__((format(printf, 3, 4))) inline int format(char* buf, std::size_t cap, const char* fmt, ...) {
    std::va_list ap;
    va_start(ap, fmt);
    const int n = vformat(buf, cap, fmt, ap);
    va_end(ap);
    return n;
}
// std::fprintf's contract (bytes written, -1 on a write error or a conversion not provided).
inline int vprint(std::FILE* f, const char* fmt, std::va_list ap) {
    detail::Sink out;
    out.file = f;
    std::va_list aq;
    va_copy(aq, ap);
    const bool ok = detail::run(out, fmt, aq);
    va_end(aq);
    return detail::result(out, ok);
}
__attribute__((format(printf, 2, 3))) inline int print(std::FILE* f, const char* fmt, ...) {
    std::va_list ap;
    va_start(ap, fmt);
    const int n = vprint(f, fmt, ap);
    va_end(ap);
    return n;
}
// std::printf's: to stdout.
__attribute__((format(printf, 1, 2))) inline int print(const char* fmt, ...) {
    std::va_list ap;
    va_start(ap, fmt);
    const int n = vprint(stdout, fmt, ap);
    va_end(ap);
    return n;
}

}  // namespace textio
