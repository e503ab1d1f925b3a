#pragma once
// Machine steps as the machine languages spell them (integers, exact decimals);
// internal to postproc. Other numbers: core/util/format.h.

#include <charconv>
#include <cstdint>
#include <string>

#include "caustic/core/util/format.h"

namespace caustic::postproc::detail {

inline void appendInt(std::string& out, std::int64_t v) {
    char buf[24];
    auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

// units * 10^-decimals as the shortest exact decimal.
inline void appendFixed(std::string& out, std::int64_t units, int decimals) {
    if (decimals == 0) return appendInt(out, units);
    if (units < 0) {
        out += '-';
        units = -units;
    }
    std::int64_t scale = 1;
    for (int k = 0; k < decimals; ++k) scale *= 10;
    appendInt(out, units / scale);
    std::int64_t frac = units % scale;
    if (frac == 0) return;
    char digits[24];
    int n = decimals;
    for (int k = decimals - 1; k >= 0; --k) {
        digits[k] = static_cast<char>('0' + frac % 10);
        frac /= 10;
    }
    while (n > 0 && digits[n - 1] == '0') --n;
    out += '.';
    out.append(digits, static_cast<std::size_t>(n));
}

}  // namespace caustic::postproc::detail
