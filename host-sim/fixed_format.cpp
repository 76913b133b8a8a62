#include "host-sim/fixed_format.hpp"

#include <charconv>
#include <cstdint>
#include <cstring>

namespace sim {

// v = m 2^e exactly (m < 2^53); v 10^precision = m 10^precision 2^e (< 2^83 2^e, in 128 bits), rounded
// to an integer q with ties to even as printf does, then written as q / 10^precision.
char* formatFixed(char* p, char* end, double v, int precision) {
    static constexpr std::uint64_t kPow10[10] = {1,      10,      100,      1000,      10000,
                                                 100000, 1000000, 10000000, 100000000, 1000000000};
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    const unsigned biased = static_cast<unsigned>(bits >> 52) & 0x7FFu;
    std::uint64_t m = bits & ((std::uint64_t{1} << 52) - 1);
    const int e = biased == 0 ? -1074 : static_cast<int>(biased) - 1075;
    if (biased != 0) m |= std::uint64_t{1} << 52;
    // NaN, infinities, |v| >= 2^52, precisions the table has not: the library's conversion.
    if (biased == 0x7FFu || e >= 0 || precision < 0 || precision > 9)
        return std::to_chars(p, end, v, std::chars_format::fixed, precision).ptr;
    const int s = -e;
    std::uint64_t q = 0;
    if (s < 84) {  // else n < 2^83 <= 2^s / 2: rounds to 0
        const unsigned __int128 n = static_cast<unsigned __int128>(m) * kPow10[precision];
        const unsigned __int128 qq = n >> s;
        if (qq >= ~std::uint64_t{0}) return std::to_chars(p, end, v, std::chars_format::fixed, precision).ptr;
        const unsigned __int128 r = n - (qq << s), half = static_cast<unsigned __int128>(1) << (s - 1);
        q = static_cast<std::uint64_t>(qq);
        if (r > half || (r == half && (q & 1u))) ++q;
    }
    // Written backwards from the end: precision decimals, the point, then the integer digits (at least
    // one), two digits per division.
    static constexpr char kPairs[] =
        "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
        "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
        "8081828384858687888990919293949596979899";
    static constexpr std::uint64_t kPow10More[20] = {1ull, 10ull, 100ull, 1000ull, 10000ull, 100000ull, 1000000ull,
        10000000ull, 100000000ull, 1000000000ull, 10000000000ull, 100000000000ull, 1000000000000ull,
        10000000000000ull, 100000000000000ull, 1000000000000000ull, 10000000000000000ull,
        100000000000000000ull, 1000000000000000000ull, 10000000000000000000ull};
    const int bits_q = 64 - __builtin_clzll(q | 1);
    int digits = (bits_q * 1233) >> 12;  // floor(log10(2^bits_q)): q has digits or digits + 1 of them
    digits += q >= kPow10More[digits] ? 1 : 0;
    if (digits <= precision) digits = precision + 1;  // "0.00x"
    if (bits >> 63) *p++ = '-';  // -0.0 and negatives that round to 0 included, as printf
    char* const out_end = p + digits + (precision > 0 ? 1 : 0);
    char* w = out_end;
    for (int k = 0; k < digits; ++k) {
        if (k == precision && precision > 0) *--w = '.';
        if (k + 1 < digits && k + 1 != precision) {  // two digits with no point between them
            const std::size_t pair = static_cast<std::size_t>(q % 100) * 2;
            q /= 100;
            *--w = kPairs[pair + 1];
            *--w = kPairs[pair];
            ++k;
        } else {
            *--w = static_cast<char>('0' + q % 10);
            q /= 10;
        }
    }
    p = out_end;
    return p;
}

}  // namespace sim
