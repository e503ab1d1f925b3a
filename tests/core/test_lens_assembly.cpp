#include <gtest/gtest.h>

#include <numeric>

#include "caustic/core/lens/annealing.h"
#include "caustic/core/lens/lens_assembly.h"
#include "caustic/core/lens/patch_grid.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/rng.h"

using namespace caustic;

TEST(PatchGrid, ShapeFollowsTheAspectAndHoldsM) {
    const PatchGrid square = makePatchGrid(1024, 1.0, 2.8, {44.8, 44.8});
    EXPECT_EQ(square.rows, 32);
    EXPECT_EQ(square.cols, 32);
    EXPECT_NEAR(square.origin_mm.x(), 0.0, 1e-12);
    EXPECT_NEAR(square.centreMm(33).x(), 1.5 * 2.8, 1e-12);
    EXPECT_NEAR(square.centreMm(33).y(), 1.5 * 2.8, 1e-12);
    const PatchGrid wide = makePatchGrid(512, 2.0, 2.8, {0, 0});
    EXPECT_EQ(wide.cols, 32);
    EXPECT_EQ(wide.rows, 16);
    const PatchGrid tall = makePatchGrid(12, 0.7, 2.8, {0, 0});  // 3 x 4 (0.75) beats 2 x 6 and 4 x 3
    EXPECT_EQ(tall.cols, 3);
    EXPECT_EQ(tall.rows, 4);
    EXPECT_THROW(makePatchGrid(1000, 25, 41, 2.8, {0, 0}), InputError);
    EXPECT_THROW(makePatchGrid(0, 1.0, 2.8, {0, 0}), InputError);
}

TEST(ProxyGradient, CollimatedPlaneSendsTheCentralRayToTheMean) {
    // Snell at the exit: a plane of slope g tilts the normal; check the ray
    // through the centre lands on the target.
    LensOptics optics;
    const Eigen::Vector2d centre(10, 20), target(14, 17);
    const double thickness = 3.0;
    Eigen::Vector2d g;
    ASSERT_TRUE(proxyGradient(centre, thickness, target, optics, g));
    const Eigen::Vector3d n = Eigen::Vector3d(g.x(), g.y(), 1.0).normalized();  // into the glass
    const Eigen::Vector3d i(0, 0, -1);
    // Refract i (glass -> air) at the normal facing it (into the glass).
    const double eta = optics.ior, cosi = -n.dot(i);
    const double k = 1 - eta * eta * (1 - cosi * cosi);
    const Eigen::Vector3d o = (eta * i + (eta * cosi - std::sqrt(k)) * n).normalized();
    const double s = (-optics.distance_mm + thickness) / o.z();
    EXPECT_NEAR(centre.x() + s * o.x(), target.x(), 1e-9);
    EXPECT_NEAR(centre.y() + s * o.y(), target.y(), 1e-9);
}

namespace {

// Kernels at the cells' centres magnified about the lens centre: a lens.
std::vector<Eigen::Vector2d> magnified(const PatchGrid& grid, double scale) {
    std::vector<Eigen::Vector2d> means;
    const Eigen::Vector2d centre = grid.origin_mm + 0.5 * Eigen::Vector2d(grid.widthMm(), grid.heightMm());
    for (const Eigen::Vector2d& c : grid.centresMm()) means.push_back(centre + scale * (c - centre));
    return means;
}

}  // namespace

TEST(Annealing, EnergyIsEquationSixAndNeverEndsAboveItsStart) {
    const PatchGrid grid = makePatchGrid(64, 8, 8, 2.8, {11.2, 11.2});
    // Hand-made gradients: two cells side by side differ only in x slope (across the edge: S).
    std::vector<Eigen::Vector2d> g(64, Eigen::Vector2d::Zero());
    g[0] = {0.1, 0.0};  // its neighbours: cell 1 (right) and cell 8 (above)
    AnnealOptions o;
    o.compatibility_weight = 2.0;
    o.smoothness_weight = 3.0;
    const double a2 = 2.8 * 2.8, m2 = 64.0 * 64.0;
    // Right edge: across = dx (S), above: along = dx (C).
    EXPECT_NEAR(arrangementEnergy(grid, g, o), (3.0 * a2 * 0.01 + 2.0 * a2 * 0.01) / m2, 1e-15);

    const std::vector<Eigen::Vector2d> means = magnified(grid, 1.3);
    std::vector<int> start(64);
    std::iota(start.begin(), start.end(), 0);
    Rng rng(5);
    for (int i = 63; i > 0; --i) std::swap(start[i], start[rng.below(i + 1)]);
    LensOptics optics;
    AnnealOptions ao;
    ao.sweeps = 300;
    const AnnealResult r = anneal(grid, means, start, std::vector<double>(64, 3.0), optics, ao);
    ASSERT_EQ(r.energy.size(), 301u);
    std::vector<Eigen::Vector2d> final_g(64);
    for (int c = 0; c < 64; ++c)
        ASSERT_TRUE(proxyGradient(grid.centreMm(c), 3.0, means[r.kernel_of_cell[c]], optics, final_g[c]));
    EXPECT_NEAR(r.energy.back(), arrangementEnergy(grid, final_g, ao), 1e-12 * r.energy.front());
    EXPECT_LT(r.energy.back(), 0.3 * r.energy.front());
    for (std::size_t k = 1; k < r.temperature.size(); ++k) EXPECT_LT(r.temperature[k], r.temperature[k - 1]);

    // The ordered magnification is the best arrangement of this set. From it,
    // with a few cells swapped (a linear assignment's small errors), the
    // annealing finds it again.
    std::vector<Eigen::Vector2d> ordered_g(64);
    for (int c = 0; c < 64; ++c) ASSERT_TRUE(proxyGradient(grid.centreMm(c), 3.0, means[c], optics, ordered_g[c]));
    const double best = arrangementEnergy(grid, ordered_g, ao);
    std::vector<int> near(64);
    std::iota(near.begin(), near.end(), 0);
    for (auto [a, b] : {std::pair{9, 10}, {20, 28}, {35, 44}, {50, 51}, {60, 53}}) std::swap(near[a], near[b]);
    const AnnealResult fixed = anneal(grid, means, near, std::vector<double>(64, 3.0), optics, ao);
    EXPECT_GT(fixed.energy.front(), 2.0 * best);
    EXPECT_LT(fixed.energy.back(), 1.0001 * best);
}

TEST(Heights, ProxiesMeetAtTheirEdgeMidpointsAndKeepTheBase) {
    const PatchGrid grid = makePatchGrid(48, 6, 8, 2.8, {0, 0});
    const std::vector<Eigen::Vector2d> means = magnified(grid, 0.6);  // converging: curved surface
    std::vector<int> identity(48);
    std::iota(identity.begin(), identity.end(), 0);
    LensOptics optics;
    const ProxyHeights h = optimiseHeights(grid, means, identity, optics, 2.0, 3);
    ASSERT_EQ(h.residual_rms.size(), 3u);
    // A magnification is a curl-free field of slopes (nearly): the proxies fit.
    double worst = 0.0, lowest = 1e9;
    for (int c = 0; c < 48; ++c) {
        const double a = grid.patch_mm;
        const Eigen::Vector2d g = h.gradients[c];
        lowest = std::min(lowest, h.thickness_mm[c] - 0.5 * a * (std::abs(g.x()) + std::abs(g.y())));
        if (c % grid.cols + 1 < grid.cols) {
            const Eigen::Vector2d g2 = h.gradients[c + 1];
            worst = std::max(
                worst, std::abs(h.thickness_mm[c] + 0.5 * a * g.x() - (h.thickness_mm[c + 1] - 0.5 * a * g2.x())));
        }
        if (c / grid.cols + 1 < grid.rows) {
            const Eigen::Vector2d g2 = h.gradients[c + grid.cols];
            worst = std::max(worst, std::abs(h.thickness_mm[c] + 0.5 * a * g.y() -
                                             (h.thickness_mm[c + grid.cols] - 0.5 * a * g2.y())));
        }
    }
    EXPECT_NEAR(lowest, 2.0, 1e-9);
    EXPECT_LT(worst, 2e-3);  // mm: the proxies meet (only re-aiming after the last solve moves them)
    // The converging lens is thicker in the middle than at the rim.
    EXPECT_GT(h.thickness_mm[3 * 8 + 4], h.thickness_mm[0]);
}

TEST(Assembly, BadOptionsAreRefused) {
    GaussianMixture mix;
    mix.width_mm = mix.height_mm = 5.6;
    for (int k = 0; k < 4; ++k)
        mix.gaussians.push_back({0.25, {1.4 + 2.8 * (k % 2), 1.4 + 2.8 * (k / 2)}, Eigen::Matrix2d::Identity()});
    AssemblyOptions o;
    o.pixel_mm = 0.3;  // does not divide 2.8
    EXPECT_THROW(assembleLens(mix, o), InputError);
    o = {};
    o.optics.distance_mm = 0.0;
    EXPECT_THROW(assembleLens(mix, o), InputError);
    o = {};
    o.optics.ior = 1.0;
    EXPECT_THROW(assembleLens(mix, o), InputError);
    o = {};
    o.rows = 3;
    o.cols = 3;
    EXPECT_THROW(assembleLens(mix, o), InputError);
}
