#pragma once
// "Light kept in the designed spot" (docs/optics.md §8): the region of the wall
// that holds 99 % of the designed surface's light, and the share of another
// surface's light (the as-milled one, through the same window) that lands in it.

#include <cstdint>
#include <vector>

#include "caustic/core/util/image.h"

namespace caustic {

// The fewest brightest pixels of `designed` that hold `share` of its light on
// the image (ties broken by pixel order). 1 marks the spot. Throws InputError
// for a share outside (0, 1], or an image with no light.
std::vector<std::uint8_t> designedSpot(const Image& designed, double share = 0.99);

// The light of `irradiance` inside `spot` (pixel units: irradiance times the
// pixel area, pixel_mm²) over `power_mm2`, the light that entered the window.
// Throws InputError for a spot of another size or power_mm2 <= 0.
double lightKept(const Image& irradiance, const std::vector<std::uint8_t>& spot, double pixel_mm, double power_mm2);

}  // namespace caustic
