#pragma once
// Shared by the two parsers.

#include <charconv>
#include <cstdint>
#include <string>
#include <string_view>
#include <system_error>

#include "caustic/postproc/program_reader.h"

namespace caustic::postproc::detail {

// The location of byte k of `bytes`, which starts at `at`.
SourceLocation advance(SourceLocation at, std::string_view bytes, std::size_t k);
// "0xC3"
std::string byteName(unsigned char c);
// The index of the first byte that is neither printable ASCII nor a blank, or npos.
std::size_t firstBadByte(std::string_view s);

// A decimal number as the languages write it: [+-]digits[.digits] or [+-].digits.
// At most 15 significant digits before the point (so that it is exact in a double).
struct Number {
    double value = 0.0;
    bool integer = true;     // no decimal point
    std::size_t length = 0;  // bytes read; 0: not a number
    bool too_long = false;   // digits beyond what a double holds exactly
};
inline Number readNumber(std::string_view s, std::size_t i) {
    Number n;
    const std::size_t start = i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    const std::size_t digits_start = i;
    int significant = 0;
    std::size_t digits = 0;
    auto digitRun = [&] {
        while (i < s.size() && s[i] >= '0' && s[i] <= '9') {
            if (s[i] != '0' || significant > 0) ++significant;
            ++digits;
            ++i;
        }
    };
    digitRun();
    if (i < s.size() && s[i] == '.') {
        n.integer = false;
        ++i;
        digitRun();
    }
    if (digits == 0) return Number{};
    n.too_long = significant > 15;
    std::size_t from = s[start] == '+' ? start + 1 : start;
    (void)digits_start;
    double v = 0.0;
    const auto res = std::from_chars(s.data() + from, s.data() + i, v, std::chars_format::fixed);
    if (res.ec != std::errc{}) return Number{};
    n.value = v;
    n.length = i - start;
    return n;
}

inline bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

}  // namespace caustic::postproc::detail
