#include "caustic/core/decomposition/sampling.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

#include "caustic/core/util/error.h"
#include "caustic/core/util/rng.h"

namespace caustic {
namespace {

// Rounding to single precision could put a point on, or just past, its
// pixel's edge; keep it strictly inside (lo, hi), so that whichever way an edge
// is assigned (rows count downwards, y upwards), the point has one pixel.
float strictlyInside(double value, double lo, double hi) {
    float v = static_cast<float>(value);
    float flo = static_cast<float>(lo), fhi = static_cast<float>(hi);
    if (double(flo) <= lo) flo = std::nextafter(flo, fhi);
    if (double(fhi) >= hi) fhi = std::nextafter(fhi, flo);
    return std::clamp(v, flo, fhi);
}

}  // namespace

std::vector<Eigen::Vector2f> sampleTarget(const Target& target, std::int64_t n, std::uint64_t seed) {
    if (n < 1) throw InputError("number of samples must be at least 1, got " + std::to_string(n));
    const Image& img = target.image;
    const double total = sum(img);
    if (!(total > 0.0)) throw InputError("target image is all black: there is no light to place");

    Rng rng(seed);
    const double offset = rng.uniform();
    const double scale = static_cast<double>(n) / total;
    const double p = target.pixelMm();

    std::vector<Eigen::Vector2f> points;
    points.reserve(static_cast<std::size_t>(n));
    double cumulative = 0.0;
    std::int64_t previous = 0;
    // The last lit pixel closes the sum (never a dark one).
    std::size_t last = img.pixels.size() - 1;
    while (last > 0 && !(img.pixels[last] > 0.0f)) --last;
    for (int row = 0; row < img.height; ++row) {
        for (int col = 0; col < img.width; ++col) {
            cumulative += img.at(col, row);
            // floor(n * F + offset) with F the cumulative fraction: counts differ from
            // n * L / total by less than one, and add up to n exactly.
            const std::size_t index = static_cast<std::size_t>(row) * img.width + col;
            const std::int64_t next =
                index == last ? n : std::min(n, static_cast<std::int64_t>(std::floor(cumulative * scale + offset)));
            const std::int64_t count = next - previous;
            previous = std::max(previous, next);
            if (count <= 0) continue;
            const Eigen::Vector2d corner = target.pixelCornerMm(col, row);
            for (std::int64_t k = 0; k < count; ++k) {
                const double u = rng.uniform(), v = rng.uniform();
                points.emplace_back(strictlyInside(corner.x() + u * p, corner.x(), corner.x() + p),
                                    strictlyInside(corner.y() + v * p, corner.y(), corner.y() + p));
            }
        }
    }
    assert(static_cast<std::int64_t>(points.size()) == n);
    return points;
}

std::vector<Eigen::Vector2f> strideSubsample(const std::vector<Eigen::Vector2f>& points, std::int64_t count) {
    const auto size = static_cast<std::int64_t>(points.size());
    if (count >= size) return points;
    std::vector<Eigen::Vector2f> out;
    out.reserve(static_cast<std::size_t>(count));
    for (std::int64_t k = 0; k < count; ++k) {
        // Centre of the k-th of `count` equal slices of the sequence.
        __extension__ using i128 = __int128;
        const auto i = static_cast<std::int64_t>((static_cast<i128>(2 * k + 1) * size) / (2 * count));
        out.push_back(points[static_cast<std::size_t>(i)]);
    }
    return out;
}

}  // namespace caustic
