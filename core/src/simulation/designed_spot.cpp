#include "caustic/core/simulation/designed_spot.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <string>

#include "caustic/core/util/error.h"

namespace caustic {

std::vector<std::uint8_t> designedSpot(const Image& designed, double share) {
    if (!(share > 0.0 && share <= 1.0)) {
        std::ostringstream m;
        m << "designed spot's share of the light must be in (0, 1], got " << share;
        throw InputError(m.str());
    }
    const std::size_t n = designed.pixels.size();
    double total = 0.0;
    for (float v : designed.pixels) total += std::max(0.0f, v);
    if (!(total > 0.0) || !std::isfinite(total)) throw InputError("designed spot: the designed picture has no light");
    std::vector<std::uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return designed.pixels[a] > designed.pixels[b]; });
    std::vector<std::uint8_t> spot(n, 0);
    double held = 0.0;
    for (std::uint32_t k : order) {
        if (held >= share * total) break;
        spot[k] = 1;
        held += std::max(0.0f, designed.pixels[k]);
    }
    return spot;
}

double lightKept(const Image& irradiance, const std::vector<std::uint8_t>& spot, double pixel_mm, double power_mm2) {
    if (spot.size() != irradiance.pixels.size())
        throw InputError("designed spot has " + std::to_string(spot.size()) + " pixels, the picture " +
                         std::to_string(irradiance.pixels.size()));
    if (!(power_mm2 > 0.0) || !std::isfinite(power_mm2) || !(pixel_mm > 0.0) || !std::isfinite(pixel_mm))
        throw InputError("light kept: the window's power and the pixel must be positive");
    double inside = 0.0;
    for (std::size_t k = 0; k < spot.size(); ++k)
        if (spot[k]) inside += irradiance.pixels[k];
    return inside * pixel_mm * pixel_mm / power_mm2;
}

}  // namespace caustic
