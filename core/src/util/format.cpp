#include "caustic/core/util/format.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace caustic {

std::string fixed(double v, int decimals) { return fmt::format("{:.{}f}", v, decimals); }

std::string trimmedFixed(double v, int decimals) {
    std::string s = fixed(v, decimals);
    if (s.find('.') != std::string::npos) {
        while (s.back() == '0') s.pop_back();
        if (s.back() == '.') s.pop_back();
    }
    if (s == "-0") s = "0";
    return s;
}

std::string general(double v) { return fmt::format("{:g}", v); }

std::string hms(double seconds) {
    const long t = std::lround(std::max(0.0, seconds));
    return fmt::format("{}:{:02}:{:02}", t / 3600, (t / 60) % 60, t % 60);
}

}  // namespace caustic
