#include "caustic/core/util/format.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace caustic {

std::string hms(double seconds) {
    const long t = std::lround(std::max(0.0, seconds));
    return fmt::format("{}:{:02}:{:02}", t / 3600, (t / 60) % 60, t % 60);
}

}  // namespace caustic
