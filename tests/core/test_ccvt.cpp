// The capacity-constrained Voronoi tessellation: capacities, centroids,
// energy, stability, and the even spacing it exists for.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "caustic/core/decomposition/ccvt.h"
#include "caustic/core/decomposition/point_grid.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/rng.h"

namespace caustic {
namespace {

std::vector<Eigen::Vector2f> uniformSquare(int n, double side, std::uint64_t seed) {
    Rng rng(seed);
    std::vector<Eigen::Vector2f> pts(n);
    for (auto& p : pts) p = Eigen::Vector2f(float(side * rng.uniform()), float(side * rng.uniform()));
    return pts;
}

std::vector<int> counts(const Ccvt& c, int m) {
    std::vector<int> k(m, 0);
    for (int o : c.owner) {
        EXPECT_TRUE(o >= 0 && o < m);
        ++k[o];
    }
    return k;
}

TEST(Ccvt, EverySiteHoldsExactlyNOverM) {
    const auto pts = uniformSquare(64 * 100, 10.0, 1);
    const Ccvt c = computeCcvt(pts, 64);
    for (int k : counts(c, 64)) EXPECT_EQ(k, 100);
    for (int k : c.capacity) EXPECT_EQ(k, 100);
    EXPECT_TRUE(c.converged);
}

TEST(Ccvt, UnevenDivisionGivesFloorOrCeiling) {
    const auto pts = uniformSquare(1003, 10.0, 2);
    const Ccvt c = computeCcvt(pts, 10);
    const auto k = counts(c, 10);
    EXPECT_EQ(std::count(k.begin(), k.end(), 101), 3);
    EXPECT_EQ(std::count(k.begin(), k.end(), 100), 7);
}

TEST(Ccvt, SitesAreCentroidsAndEnergyNeverRises) {
    const auto pts = uniformSquare(50 * 64, 8.0, 3);
    const Ccvt c = computeCcvt(pts, 50);
    std::vector<Eigen::Vector2d> centroid(50, Eigen::Vector2d::Zero());
    for (std::size_t i = 0; i < pts.size(); ++i) centroid[c.owner[i]] += pts[i].cast<double>() / 64.0;
    for (int s = 0; s < 50; ++s) EXPECT_NEAR((centroid[s] - c.sites[s]).norm(), 0.0, 1e-9);
    for (std::size_t k = 1; k < c.energy.size(); ++k) EXPECT_LE(c.energy[k], c.energy[k - 1] * (1 + 1e-12));
    EXPECT_LT(c.energy.back(), c.energy.front());
}

TEST(Ccvt, ConvergedWithAllPairsLeavesNoSwapThatHelps) {
    const auto pts = uniformSquare(20 * 30, 5.0, 4);
    const Ccvt c = computeCcvt(pts, 20, {500, 19});
    ASSERT_TRUE(c.converged);
    // Balzer's stability: for every pair of sites, the best point of each to
    // move gains less together than nothing.
    for (int i = 0; i < 20; ++i)
        for (int j = i + 1; j < 20; ++j) {
            double best_i = -1e300, best_j = -1e300;
            for (std::size_t p = 0; p < pts.size(); ++p) {
                const Eigen::Vector2d x = pts[p].cast<double>();
                const double g = (x - c.sites[i]).squaredNorm() - (x - c.sites[j]).squaredNorm();
                if (c.owner[p] == i) best_i = std::max(best_i, g);
                if (c.owner[p] == j) best_j = std::max(best_j, -g);
            }
            EXPECT_LE(best_i + best_j, 1e-9) << i << " " << j;
        }
}

TEST(Ccvt, SitesAreEvenlySpacedOnUniformDensity) {
    // The point of a CCVT: blue-noise sites. Nearest-neighbour distances of a
    // hexagonal-ish arrangement vary little (random points: about 52 %).
    const int m = 256;
    const auto pts = uniformSquare(m * 128, 16.0, 5);
    const Ccvt c = computeCcvt(pts, m);
    const PointGrid grid(c.sites);
    double s = 0, ss = 0;
    for (int i = 0; i < m; ++i) {
        const int j = grid.kNearest(c.sites[i], 1, i).at(0);
        const double d = (c.sites[i] - c.sites[j]).norm();
        s += d;
        ss += d * d;
    }
    const double mean = s / m, cv = std::sqrt(ss / m - mean * mean) / mean;
    EXPECT_LT(cv, 0.15);
    // Hexagonal packing of m sites on 256 mm^2 has spacing sqrt(2 A / (sqrt(3) m))
    // = 1.07 mm; random sites have a mean nearest-neighbour distance of
    // 0.5 / sqrt(density) = 0.5 mm. A CCVT comes close to the first.
    const double hexagonal = std::sqrt(2.0 * 256.0 / (std::sqrt(3.0) * m));
    EXPECT_GT(mean, 0.8 * hexagonal);
    EXPECT_LT(mean, 1.0 * hexagonal);
}

TEST(Ccvt, KnnRadiusMatchesTheDensity) {
    // k points of a uniform density rho lie within sqrt(k / (pi rho)).
    const int m = 64, per = 400;
    const auto pts = uniformSquare(m * per, 20.0, 6);
    const Ccvt c = computeCcvt(pts, m);
    const auto radii = knnRadii(pts, c);
    const double expected = std::sqrt(per / (std::numbers::pi * pts.size() / 400.0));
    double mean = 0;
    int interior = 0;
    for (int i = 0; i < m; ++i) {
        const auto& s = c.sites[i];
        if (s.minCoeff() < 2 * expected || s.maxCoeff() > 20 - 2 * expected) continue;  // the edge cuts the disc
        mean += radii[i];
        ++interior;
    }
    ASSERT_GT(interior, 10);
    EXPECT_NEAR(mean / interior, expected, 0.03 * expected);
}

TEST(PointGrid, KNearestMatchesBruteForce) {
    const auto pts = uniformSquare(3000, 10.0, 7);
    std::vector<Eigen::Vector2d> p(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) p[i] = pts[i].cast<double>();
    const PointGrid grid(p);
    Rng rng(8);
    for (int q = 0; q < 50; ++q) {
        // Queries inside and well outside the points' box.
        const Eigen::Vector2d x(-5 + 20 * rng.uniform(), -5 + 20 * rng.uniform());
        std::vector<std::pair<double, int>> all;
        for (std::size_t i = 0; i < p.size(); ++i) all.emplace_back((p[i] - x).squaredNorm(), int(i));
        std::sort(all.begin(), all.end());
        const auto got = grid.kNearest(x, 17);
        ASSERT_EQ(got.size(), 17u);
        for (int k = 0; k < 17; ++k) EXPECT_EQ(got[k], all[k].second);
        EXPECT_DOUBLE_EQ(grid.kthDistance(x, 17), std::sqrt(all[16].first));
    }
}

TEST(CcvtBadInput, SiteCounts) {
    const auto pts = uniformSquare(10, 1.0, 9);
    EXPECT_THROW(computeCcvt(pts, 0), InputError);
    EXPECT_THROW(computeCcvt(pts, -3), InputError);
    EXPECT_THROW(computeCcvt(pts, 11), InputError);
    EXPECT_NO_THROW(computeCcvt(pts, 10));
}

}  // namespace
}  // namespace caustic
