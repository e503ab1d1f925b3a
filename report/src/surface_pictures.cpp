#include "caustic/report/surface_pictures.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "caustic/core/util/error.h"
#include "caustic/report/svg_plot.h"

namespace caustic::report {
namespace {

// The surface's thickness averaged over blocks of f x f samples, picture rows
// top (largest y) first.
struct Blocks {
    int width = 0, height = 0, factor = 1;
    std::vector<double> t;  // row-major, row 0 at the top
    double at(int c, int r) const { return t[static_cast<std::size_t>(r) * width + c]; }
};

Blocks blockMeans(const Surface& s, int max_side) {
    if (s.nx <= 0 || s.ny <= 0 || s.thickness_mm.size() != static_cast<std::size_t>(s.nx) * s.ny)
        throw InputError("a picture of an empty surface");
    Blocks b;
    b.factor = std::max(1, (std::max(s.nx, s.ny) + max_side - 1) / std::max(1, max_side));
    b.width = (s.nx + b.factor - 1) / b.factor;
    b.height = (s.ny + b.factor - 1) / b.factor;
    b.t.assign(static_cast<std::size_t>(b.width) * b.height, 0.0);
    for (int r = 0; r < b.height; ++r)
        for (int c = 0; c < b.width; ++c) {
            double sum = 0.0;
            int n = 0;
            // Picture row r holds the samples of the r-th block from the top.
            for (int jj = r * b.factor; jj < std::min(s.ny, (r + 1) * b.factor); ++jj)
                for (int i = c * b.factor; i < std::min(s.nx, (c + 1) * b.factor); ++i) {
                    sum += s.at(i, s.ny - 1 - jj);
                    ++n;
                }
            b.t[static_cast<std::size_t>(r) * b.width + c] = sum / n;
        }
    return b;
}

}  // namespace

std::array<std::uint8_t, 3> viridis(double t) {
    // matplotlib's viridis at 0, 1/9, ..., 1.
    static const std::uint8_t kStops[10][3] = {
        {0x44, 0x01, 0x54}, {0x48, 0x28, 0x78}, {0x3e, 0x49, 0x89}, {0x31, 0x68, 0x8e}, {0x26, 0x82, 0x8e},
        {0x1f, 0x9e, 0x89}, {0x35, 0xb7, 0x79}, {0x6e, 0xce, 0x58}, {0xb5, 0xde, 0x2b}, {0xfd, 0xe7, 0x25}};
    if (!std::isfinite(t)) t = 0.0;
    t = std::clamp(t, 0.0, 1.0) * 9.0;
    const int k = std::min(8, static_cast<int>(t));
    const double f = t - k;
    std::array<std::uint8_t, 3> out{};
    for (int c = 0; c < 3; ++c)
        out[c] = static_cast<std::uint8_t>(std::lround(kStops[k][c] + f * (kStops[k + 1][c] - kStops[k][c])));
    return out;
}

Image shadedRelief(const Surface& s, const ReliefOptions& o) {
    const Blocks b = blockMeans(s, o.max_side_px);
    const double p = s.pixel_mm * b.factor;
    const double az = o.azimuth_deg * std::numbers::pi / 180.0, el = o.elevation_deg * std::numbers::pi / 180.0;
    // Light direction in picture coordinates (x right, y up, z out of the milled face).
    const double lx = std::cos(el) * std::cos(az), ly = std::cos(el) * std::sin(az), lz = std::sin(el);
    Image img(b.width, b.height, 0.0f);
    for (int r = 0; r < b.height; ++r)
        for (int c = 0; c < b.width; ++c) {
            // The milled face is z = -T: its height falls where T grows.
            auto z = [&](int cc, int rr) {
                return -b.at(std::clamp(cc, 0, b.width - 1), std::clamp(rr, 0, b.height - 1)) * o.exaggeration;
            };
            const double dzdx = (z(c + 1, r) - z(c - 1, r)) / ((std::min(c + 1, b.width - 1) - std::max(c - 1, 0)) * p);
            // Row index grows downwards (towards smaller y).
            const double dzdy =
                (z(c, r - 1) - z(c, r + 1)) / ((std::min(r + 1, b.height - 1) - std::max(r - 1, 0)) * p);
            const double nx = -dzdx, ny = -dzdy, nz = 1.0;
            const double norm = std::sqrt(nx * nx + ny * ny + nz * nz);
            const double shade = std::max(0.0, (nx * lx + ny * ly + nz * lz) / norm);
            img.at(c, r) = static_cast<float>(shade);
        }
    return img;
}

RgbImage heightMapPicture(const Surface& s, double lo, double hi, int max_side_px) {
    assert(hi > lo);
    const Blocks b = blockMeans(s, max_side_px);
    RgbImage img(b.width, b.height);
    for (int r = 0; r < b.height; ++r)
        for (int c = 0; c < b.width; ++c) {
            const auto rgb = viridis((b.at(c, r) - lo) / (hi - lo));
            const std::size_t k = (static_cast<std::size_t>(r) * b.width + c) * 3;
            img.rgb[k] = rgb[0], img.rgb[k + 1] = rgb[1], img.rgb[k + 2] = rgb[2];
        }
    return img;
}

std::string svgColourBar(double lo, double hi, const std::string& label, int height_px) {
    const AxisTicks t = niceTicks(lo, hi, 6);
    const int width = 140;
    const double top = 12.0, bar_h = height_px - 24.0, bar_x = 14.0, bar_w = 24.0;
    auto ypx = [&](double v) { return top + bar_h - (v - lo) / (hi - lo) * bar_h; };
    std::ostringstream s;
    s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height_px
      << "\" viewBox=\"0 0 " << width << ' ' << height_px
      << "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n";
    s << "<defs><linearGradient id=\"scale\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\n";
    for (int k = 0; k <= 10; ++k) {
        const auto c = viridis(k / 10.0);
        char hex[8];
        std::snprintf(hex, sizeof hex, "#%02x%02x%02x", c[0], c[1], c[2]);
        s << "<stop offset=\"" << k / 10.0 << "\" stop-color=\"" << hex << "\"/>\n";
    }
    s << "</linearGradient></defs>\n";
    s << "<rect x=\"0\" y=\"0\" width=\"" << width << "\" height=\"" << height_px << "\" fill=\"#ffffff\"/>\n";
    s << "<rect x=\"" << bar_x << "\" y=\"" << top << "\" width=\"" << bar_w << "\" height=\"" << bar_h
      << "\" fill=\"url(#scale)\" stroke=\"#000000\"/>\n";
    for (double v : t.values) {
        if (v < lo - 1e-9 * (hi - lo) || v > hi + 1e-9 * (hi - lo)) continue;  // only ticks on the bar
        char y[16];
        std::snprintf(y, sizeof y, "%.2f", ypx(v));
        s << "<line x1=\"" << bar_x + bar_w << "\" y1=\"" << y << "\" x2=\"" << bar_x + bar_w + 5 << "\" y2=\"" << y
          << "\" stroke=\"#000000\"/>\n";
        s << "<text class=\"tick\" x=\"" << bar_x + bar_w + 8 << "\" y=\"" << y << "\" dy=\"4\">"
          << xmlEscape(formatTick(v, t.decimals)) << "</text>\n";
    }
    const double cx = width - 16.0, cy = top + bar_h / 2;
    s << "<text class=\"label\" x=\"" << cx << "\" y=\"" << cy << "\" text-anchor=\"middle\" transform=\"rotate(-90 "
      << cx << ' ' << cy << ")\">" << xmlEscape(label) << "</text>\n";
    s << "</svg>\n";
    return s.str();
}

}  // namespace caustic::report
