#include "caustic/core/decomposition/mixture_render.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace caustic {

Image renderMixture(const GaussianMixture& mixture, const Target& grid, double cutoff) {
    const int w = grid.image.width, h = grid.image.height;
    const double p = grid.pixelMm();
    const double box_var = p * p / 12.0;
    Image out(w, h);
    struct Prepared {
        double mx, my, ia, ib, ic, scale;
        int x0, x1, y0, y1;  // pixel bounding box, inclusive
    };
    std::vector<Prepared> prepared;
    prepared.reserve(mixture.gaussians.size());
    for (const Gaussian& g : mixture.gaussians) {
        const double a = g.cov_mm2(0, 0) + box_var, b = g.cov_mm2(0, 1), c = g.cov_mm2(1, 1) + box_var;
        const double det = a * c - b * b;
        if (!(det > 0.0)) continue;
        const double hx = cutoff * std::sqrt(a), hy = cutoff * std::sqrt(c);
        // Pixel columns grow with x; rows grow downwards (row 0 is the top, y = H).
        const Eigen::Vector2d rel = g.mean_mm - grid.origin_mm;
        Prepared k{g.mean_mm.x(),
                   g.mean_mm.y(),
                   c / det,
                   -b / det,
                   a / det,
                   g.weight * p * p / (2.0 * std::numbers::pi * std::sqrt(det)),
                   static_cast<int>(std::floor((rel.x() - hx) / p)),
                   static_cast<int>(std::floor((rel.x() + hx) / p)),
                   static_cast<int>(std::floor((grid.height_mm - rel.y() - hy) / p)),
                   static_cast<int>(std::floor((grid.height_mm - rel.y() + hy) / p))};
        k.x0 = std::max(k.x0, 0);
        k.y0 = std::max(k.y0, 0);
        k.x1 = std::min(k.x1, w - 1);
        k.y1 = std::min(k.y1, h - 1);
        if (k.x0 > k.x1 || k.y0 > k.y1) continue;
        prepared.push_back(k);
    }
    const double c2 = cutoff * cutoff;
    // Bands of rows in parallel: each band owns its pixels, so no two threads
    // write the same one.
    constexpr int kBand = 16;
    const int bands = (h + kBand - 1) / kBand;
#pragma omp parallel for schedule(dynamic, 1)
    for (int band = 0; band < bands; ++band) {
        const int r0 = band * kBand, r1 = std::min(h, r0 + kBand) - 1;
        for (const Prepared& k : prepared) {
            const int y0 = std::max(k.y0, r0), y1 = std::min(k.y1, r1);
            for (int row = y0; row <= y1; ++row) {
                const double dy = grid.pixelCentreMm(0, row).y() - k.my;
                for (int col = k.x0; col <= k.x1; ++col) {
                    const double dx = grid.pixelCentreMm(col, row).x() - k.mx;
                    const double d2 = k.ia * dx * dx + 2.0 * k.ib * dx * dy + k.ic * dy * dy;
                    if (d2 < c2) out.at(col, row) += static_cast<float>(k.scale * std::exp(-0.5 * d2));
                }
            }
        }
    }
    return out;
}

namespace {

// Blends colour into pixel (x, y) with coverage `alpha`.
void blend(RgbImage& img, int x, int y, const std::uint8_t colour[3], double alpha) {
    if (x < 0 || y < 0 || x >= img.width || y >= img.height || alpha <= 0.0) return;
    std::uint8_t* px = &img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3];
    for (int k = 0; k < 3; ++k) px[k] = static_cast<std::uint8_t>(std::lround(px[k] + alpha * (colour[k] - px[k])));
}

// Bilinear splat of a point at continuous pixel coordinates: a cheap anti-aliased pen.
void splat(RgbImage& img, double fx, double fy, const std::uint8_t colour[3], double strength) {
    const int x = static_cast<int>(std::floor(fx - 0.5)), y = static_cast<int>(std::floor(fy - 0.5));
    const double tx = fx - 0.5 - x, ty = fy - 0.5 - y;
    blend(img, x, y, colour, strength * (1 - tx) * (1 - ty));
    blend(img, x + 1, y, colour, strength * tx * (1 - ty));
    blend(img, x, y + 1, colour, strength * (1 - tx) * ty);
    blend(img, x + 1, y + 1, colour, strength * tx * ty);
}

}  // namespace

RgbImage drawKernelEllipses(const GaussianMixture& mixture, const Target& target, int scale, double sigmas) {
    scale = std::max(scale, 1);
    const Image display = encodeForDisplay(target.image, maxValue(target.image));
    RgbImage out(target.image.width * scale, target.image.height * scale);
    for (int y = 0; y < out.height; ++y)
        for (int x = 0; x < out.width; ++x) {
            // The target dimmed, so the ellipses stand out on white areas too.
            const auto v = static_cast<std::uint8_t>(std::lround(200.0 * display.at(x / scale, y / scale)));
            std::uint8_t* px = &out.rgb[(static_cast<std::size_t>(y) * out.width + x) * 3];
            px[0] = px[1] = px[2] = v;
        }
    const double px_per_mm = scale / target.pixelMm();
    auto toPixel = [&](const Eigen::Vector2d& wall) {
        const Eigen::Vector2d rel = wall - target.origin_mm;
        return Eigen::Vector2d(rel.x() * px_per_mm, (target.height_mm - rel.y()) * px_per_mm);
    };
    static constexpr std::uint8_t kRing[3] = {255, 96, 32};
    static constexpr std::uint8_t kCentre[3] = {64, 200, 255};
    for (const Gaussian& g : mixture.gaussians) {
        const SymmetricEigen2 e = eigenSymmetric2(g.cov_mm2);
        const Eigen::Vector2d major = e.major * (sigmas * std::sqrt(std::max(e.lambda_max, 0.0)));
        const Eigen::Vector2d minor =
            Eigen::Vector2d(-e.major.y(), e.major.x()) * (sigmas * std::sqrt(std::max(e.lambda_min, 0.0)));
        const double circumference_px = 2.0 * std::numbers::pi * major.norm() * px_per_mm;
        const int steps = std::clamp(static_cast<int>(circumference_px * 2.0), 16, 1 << 16);
        for (int s = 0; s < steps; ++s) {
            const double t = 2.0 * std::numbers::pi * s / steps;
            const Eigen::Vector2d q = toPixel(g.mean_mm + std::cos(t) * major + std::sin(t) * minor);
            splat(out, q.x(), q.y(), kRing, 0.9);
        }
        const Eigen::Vector2d c = toPixel(g.mean_mm);
        splat(out, c.x(), c.y(), kCentre, 1.0);
    }
    return out;
}

}  // namespace caustic
