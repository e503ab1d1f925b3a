#pragma once
// Pictures of a surface for people: a shaded relief and a height map in
// colour with its scale (an SVG colour bar with ticks in mm). Both look at the
// lens from the milled side's top view in the optics frame: +x right, +y up
// (picture row 0 is the largest y), at most `max_side_px` pixels a side (each
// pixel the mean of its block of samples).

#include <array>
#include <cstdint>
#include <string>

#include "caustic/core/lens/surface.h"
#include "caustic/core/util/image.h"

namespace caustic::report {

// Matplotlib's viridis (its 10 published stops, linear between): t in [0, 1], clamped.
std::array<std::uint8_t, 3> viridis(double t);

struct ReliefOptions {
    int max_side_px = 1024;
    double azimuth_deg = 315.0;   // where the light comes from, counter-clockwise from +x (degrees): upper left
    double elevation_deg = 45.0;  // the light's height above the horizon (degrees)
    double exaggeration = 1.0;    // vertical scale of the relief (1: true slopes)
};

// Lambertian shading of the milled face z = -T(x, y) under a distant light.
Image shadedRelief(const Surface& surface, const ReliefOptions& options = {});

// T in viridis, dark at `lo_mm`, yellow at `hi_mm` (lo < hi).
RgbImage heightMapPicture(const Surface& surface, double lo_mm, double hi_mm, int max_side_px = 1024);

// A vertical colour bar from lo to hi (viridis), with nice ticks and `label`
// (e.g. "glass thickness T (mm)"); a standalone SVG document.
std::string svgColourBar(double lo, double hi, const std::string& label, int height_px = 360);

}  // namespace caustic::report
