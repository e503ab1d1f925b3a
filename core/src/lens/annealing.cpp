#include "caustic/core/lens/annealing.h"

#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "caustic/core/util/error.h"
#include "caustic/core/util/rng.h"

namespace caustic {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The weighted term of one edge between cells whose gradients are a and b;
// `horizontal`: the cells are left and right neighbours (the edge runs along y).
inline double edgeTerm(const Eigen::Vector2d& a, const Eigen::Vector2d& b, bool horizontal, double wc, double ws) {
    const double dx = a.x() - b.x(), dy = a.y() - b.y();
    const double along = horizontal ? dy : dx, across = horizontal ? dx : dy;
    return wc * along * along + ws * across * across;
}

struct Energy {
    const PatchGrid& grid;
    double wc, ws;

    // Sum of the terms of the edges of cell c (without a^2 / m^2).
    double ofCell(const std::vector<Eigen::Vector2d>& g, int c) const {
        const int col = c % grid.cols, row = c / grid.cols;
        double e = 0.0;
        if (col > 0) e += edgeTerm(g[c - 1], g[c], true, wc, ws);
        if (col + 1 < grid.cols) e += edgeTerm(g[c], g[c + 1], true, wc, ws);
        if (row > 0) e += edgeTerm(g[c - grid.cols], g[c], false, wc, ws);
        if (row + 1 < grid.rows) e += edgeTerm(g[c], g[c + grid.cols], false, wc, ws);
        return e;
    }
    // The terms of every edge touching c or d, each once.
    double ofPair(const std::vector<Eigen::Vector2d>& g, int c, int d) const {
        double e = ofCell(g, c) + ofCell(g, d);
        const int lo = std::min(c, d), hi = std::max(c, d);
        if (hi - lo == 1 && lo / grid.cols == hi / grid.cols) e -= edgeTerm(g[lo], g[hi], true, wc, ws);
        if (hi - lo == grid.cols) e -= edgeTerm(g[lo], g[hi], false, wc, ws);
        return e;
    }
    double total(const std::vector<Eigen::Vector2d>& g) const {
        double e = 0.0;
        for (int c = 0; c < grid.cells(); ++c) {
            if (c % grid.cols + 1 < grid.cols) e += edgeTerm(g[c], g[c + 1], true, wc, ws);
            if (c / grid.cols + 1 < grid.rows) e += edgeTerm(g[c], g[c + grid.cols], false, wc, ws);
        }
        return e;
    }
    double scale() const {
        const double m = grid.cells();
        return grid.patch_mm * grid.patch_mm / (m * m);
    }
};

}  // namespace

double arrangementEnergy(const PatchGrid& grid, const std::vector<Eigen::Vector2d>& gradients, const AnnealOptions& o) {
    assert(gradients.size() == static_cast<std::size_t>(grid.cells()));
    const Energy energy{grid, o.compatibility_weight, o.smoothness_weight};
    return energy.total(gradients) * energy.scale();
}

AnnealResult anneal(const PatchGrid& grid, const std::vector<Eigen::Vector2d>& means, const std::vector<int>& start,
                    const std::vector<double>& thickness, const LensOptics& optics, const AnnealOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    const int m = grid.cells();
    assert(static_cast<int>(start.size()) == m && static_cast<int>(means.size()) == m);
    assert(static_cast<int>(thickness.size()) == m);
    if (o.sweeps < 0 || !(o.initial_temperature >= 0.0) ||
        !(o.final_temperature_ratio > 0.0 && o.final_temperature_ratio <= 1.0) || o.swap_radius_cells < 1 ||
        !(o.compatibility_weight >= 0.0) || !(o.smoothness_weight >= 0.0))
        throw InputError(
            "annealing options out of range (sweeps >= 0, initial_temperature >= 0, "
            "0 < final_temperature_ratio <= 1, swap_radius_cells >= 1, weights >= 0)");

    const Energy energy{grid, o.compatibility_weight, o.smoothness_weight};
    const std::vector<Eigen::Vector2d> centres = grid.centresMm();
    auto gradientOf = [&](int cell, int kernel, Eigen::Vector2d& g) {
        return proxyGradient(centres[cell], thickness[cell], means[kernel], optics, g);
    };

    AnnealResult r;
    r.kernel_of_cell = start;
    std::vector<Eigen::Vector2d> g(m);
    for (int c = 0; c < m; ++c)
        if (!gradientOf(c, start[c], g[c])) {
            std::ostringstream msg;
            msg << "the patch at (" << centres[c].x() << ", " << centres[c].y() << ") mm cannot reach its kernel at ("
                << means[start[c]].x() << ", " << means[start[c]].y() << ") mm: the deviation is too large";
            throw InputError(msg.str());
        }
    double e = energy.total(g);
    r.energy.push_back(e * energy.scale());
    if (m < 2 || o.sweeps == 0) {
        r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return r;
    }

    Rng rng(o.seed);
    const int radius = o.swap_radius_cells;
    auto propose = [&](int& c, int& d) {
        for (;;) {
            c = static_cast<int>(rng.below(m));
            const int dc = static_cast<int>(rng.below(2 * radius + 1)) - radius;
            const int dr = static_cast<int>(rng.below(2 * radius + 1)) - radius;
            const int col = c % grid.cols + dc, row = c / grid.cols + dr;
            if ((dc || dr) && col >= 0 && col < grid.cols && row >= 0 && row < grid.rows) {
                d = row * grid.cols + col;
                return;
            }
        }
    };
    // The change in energy from swapping the kernels of c and d; leaves the
    // swapped gradients in gc, gd (or returns inf when a proxy cannot reach).
    auto delta = [&](int c, int d, Eigen::Vector2d& gc, Eigen::Vector2d& gd) {
        if (!gradientOf(c, r.kernel_of_cell[d], gc) || !gradientOf(d, r.kernel_of_cell[c], gd)) return kInf;
        const double before = energy.ofPair(g, c, d);
        const Eigen::Vector2d old_c = g[c], old_d = g[d];
        g[c] = gc;
        g[d] = gd;
        const double after = energy.ofPair(g, c, d);
        g[c] = old_c;
        g[d] = old_d;
        return after - before;
    };

    const int edges = grid.rows * (grid.cols - 1) + grid.cols * (grid.rows - 1);
    const double t_first = o.initial_temperature * e / std::max(edges, 1);

    for (int sweep = 0; sweep < o.sweeps; ++sweep) {
        const double frac = o.sweeps > 1 ? static_cast<double>(sweep) / (o.sweeps - 1) : 1.0;
        const double temperature = t_first * std::pow(o.final_temperature_ratio, frac);
        r.temperature.push_back(temperature * energy.scale());
        for (int step = 0; step < m; ++step) {
            int c, d;
            propose(c, d);
            Eigen::Vector2d gc, gd;
            const double de = delta(c, d, gc, gd);
            ++r.proposals;
            const bool accept =
                de <= 0.0 || (std::isfinite(de) && temperature > 0.0 && rng.uniform() < std::exp(-de / temperature));
            if (!accept) continue;
            ++r.accepted;
            std::swap(r.kernel_of_cell[c], r.kernel_of_cell[d]);
            g[c] = gc;
            g[d] = gd;
            e += de;
        }
        // Re-sum now and then so that rounding in the running total cannot drift.
        if (sweep % 16 == 15) e = energy.total(g);
        r.energy.push_back(e * energy.scale());
    }
    r.energy.back() = energy.total(g) * energy.scale();
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

}  // namespace caustic
