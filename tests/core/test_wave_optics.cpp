// Scalar wave optics over a window (docs/optics.md §8) against closed forms: a flat
// square window's sinc² spot, a prism's shift (Snell's angle), a thin lens's
// focus; the ray tracer and the wave result on a smooth micropatch; the
// sampling rule (what happens when the pitch is too coarse); "light kept in
// the designed spot" on a rough and a smooth copy of a patch; bad input.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <vector>

#include "caustic/core/lens/micropatch.h"
#include "caustic/core/simulation/designed_spot.h"
#include "caustic/core/simulation/patch_wave_check.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/simulation/wave_optics.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/rng.h"

namespace caustic {
namespace {

constexpr double kEta = 1.49;

// T = t0 + gx x - r^2 / (2 R) (R = 0: no lens term) about `centre`.
Surface face(int n, double p, double t0, double gx, double R = 0.0, Eigen::Vector2d centre = {0.0, 0.0}) {
    Surface s = makeSlab(n, n, p, t0);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d q = s.sampleMm(i, j) - centre;
            s.at(i, j) = static_cast<float>(t0 + gx * q.x() - (R > 0.0 ? q.squaredNorm() / (2.0 * R) : 0.0));
        }
    s.ior = kEta;
    s.distance_mm = 250.0;
    return s;
}

WallGrid grid(Eigen::Vector2d centre, double half_mm, double pixel_mm) {
    WallGrid g;
    g.pixel_mm = pixel_mm;
    g.nx = g.ny = static_cast<int>(std::lround(2.0 * half_mm / pixel_mm));
    g.origin_mm = centre - 0.5 * Eigen::Vector2d(g.widthMm(), g.heightMm());
    return g;
}

Eigen::Vector2d pixelCentre(const WallGrid& g, int col, int row) {
    return g.origin_mm + Eigen::Vector2d((col + 0.5) * g.pixel_mm, g.heightMm() - (row + 0.5) * g.pixel_mm);
}

struct Moments {
    double power = 0.0;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
};

Moments moments(const Image& im, const WallGrid& g) {
    Moments m;
    for (int r = 0; r < im.height; ++r)
        for (int c = 0; c < im.width; ++c) {
            const double w = im.at(c, r);
            const Eigen::Vector2d x = pixelCentre(g, c, r);
            m.power += w;
            m.mean += w * x;
            m.cov += w * x * x.transpose();
        }
    m.mean /= m.power;
    m.cov = m.cov / m.power - m.mean * m.mean.transpose();
    m.power *= g.pixel_mm * g.pixel_mm;
    return m;
}

double sinc(double x) { return x == 0.0 ? 1.0 : std::sin(std::numbers::pi * x) / (std::numbers::pi * x); }

// A 0.06 mm square window of a flat slab, 250 mm away: Fraunhofer's
// (W^2 / (lambda z))^2 sinc^2(W x / (lambda z)) sinc^2(W y / (lambda z)), the
// Fresnel number W^2 / (4 lambda z) being 0.007.
TEST(WaveOptics, FlatSquareWindowGivesTheSincSquaredSpot) {
    const Surface slab = face(100, 0.01, 1.0, 0.0);
    const double W = 0.06, lambda = 550e-6, z = 250.0 - 1.0;
    WaveOptions o;
    o.window_origin_mm = Eigen::Vector2d(0.5 - W / 2, 0.5 - W / 2);
    o.window_size_mm = Eigen::Vector2d(W, W);
    o.wavelengths_nm = {550.0};
    o.pitch_mm = 0.002;
    o.wall = grid({0.5, 0.5}, 6.0, 0.05);
    const WaveResult r = propagateWave(slab, o);
    EXPECT_EQ(r.aliased_share, 0.0);
    EXPECT_EQ(r.samples_x, 30);
    const double peak = std::pow(W * W / (lambda * z), 2);
    double worst = 0.0;
    for (int row = 0; row < r.irradiance.height; ++row)
        for (int col = 0; col < r.irradiance.width; ++col) {
            const Eigen::Vector2d q = pixelCentre(r.wall, col, row) - Eigen::Vector2d(0.5, 0.5);
            const double expect = peak * std::pow(sinc(W * q.x() / (lambda * z)) * sinc(W * q.y() / (lambda * z)), 2);
            worst = std::max(worst, std::abs(r.irradiance.at(col, row) - expect));
        }
    EXPECT_LT(worst, 0.02 * peak);
    // The first zero along x, lambda z / W = 2.28 mm from the centre: dark.
    const int centre_row = r.irradiance.height / 2;
    const int zero_col = static_cast<int>((0.5 + lambda * z / W - r.wall.origin_mm.x()) / r.wall.pixel_mm);
    EXPECT_LT(r.irradiance.at(zero_col, centre_row), 0.01 * peak);
}

// A prism of slope g deflects by Snell's delta = asin(n sin a) - a, a = atan g:
// its 1 mm window's spot lands (D - T_c) tan(delta) across. The thin element
// and the paraxial transform put it at (n - 1) g z instead, which differs by
// terms of order g^3 z (0.05 mm at g = 0.1): the tolerance.
TEST(WaveOptics, PrismShiftsTheSpotBySnellsAngle) {
    for (double g : {0.05, 0.1}) {
        const Surface prism = face(300, 0.01, 2.0, g, 0.0, {1.5, 1.5});
        const double a = std::atan(g), delta = std::asin(kEta * std::sin(a)) - a;
        const double shift = (250.0 - 2.0) * std::tan(delta);
        WaveOptions o;
        o.window_origin_mm = Eigen::Vector2d(1.0, 1.0);
        o.window_size_mm = Eigen::Vector2d(1.0, 1.0);
        o.wavelengths_nm = {550.0};
        o.wall = grid({1.5 + shift, 1.5}, 2.0, 0.05);
        const WaveResult r = propagateWave(prism, o);
        EXPECT_EQ(r.aliased_share, 0.0);
        const Moments m = moments(r.irradiance, r.wall);
        SCOPED_TRACE(g);
        EXPECT_NEAR(m.mean.x() - 1.5, shift, 0.004 * shift + 0.01);
        EXPECT_NEAR(m.mean.y(), 1.5, 0.005);
        EXPECT_NEAR(m.power, 1.0, 0.03);  // the window's light, but for diffraction beyond the 4 mm grid
    }
}

// A plano-convex thin lens T = t0 - r^2 / (2 R) focuses at f = R / (n - 1): of
// walls at z = f (1 +- 2 %, +- 4 %), the one at f is brightest at the axis,
// the vertex of a parabola through them lies within 0.5 % of f, and the focus
// is the square aperture's Fraunhofer peak (W^2 / (lambda f))^2. (Fresnel
// number 36: the focal shift is under 0.1 %.)
TEST(WaveOptics, ThinLensFocusesAtItsFocalLength) {
    const double f = 100.0, R = f * (kEta - 1.0), W = 2.0, lambda = 550e-6;
    const Surface lens = face(220, 0.01, 1.0, 0.0, R, {1.1, 1.1});
    std::vector<double> centre;
    const std::vector<double> ratios = {0.96, 0.98, 1.0, 1.02, 1.04};
    for (double k : ratios) {
        WaveOptions o;
        o.window_origin_mm = Eigen::Vector2d(0.1, 0.1);
        o.window_size_mm = Eigen::Vector2d(W, W);
        o.wavelengths_nm = {550.0};
        o.distance_mm = f * k + 1.0;              // the thin element sits at T_c = 1 mm
        o.wall = grid({1.1, 1.1}, 0.006, 0.004);  // 3 x 3 pixels, the middle one on the axis
        const WaveResult r = propagateWave(lens, o);
        EXPECT_EQ(r.aliased_share, 0.0);
        centre.push_back(r.irradiance.at(1, 1));
    }
    for (std::size_t k = 0; k < centre.size(); ++k)
        if (k != 2) {
            EXPECT_GT(centre[2], centre[k]) << ratios[k];
        }
    // Parabola through the three middle points.
    const double y0 = centre[1], y1 = centre[2], y2 = centre[3];
    const double vertex = 1.0 + 0.02 * 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2);
    EXPECT_NEAR(vertex, 1.0, 0.005);
    const double peak = std::pow(W * W / (lambda * f), 2);
    EXPECT_NEAR(centre[2] / peak, 1.0, 0.03);
}

// A smooth micropatch, traced and propagated onto the same wall grid: the
// same light, the same mean and covariance, and nearly the same picture (the
// wave picture has diffraction's ripples at the spot's edge; the total
// variation distance between the two normalised pictures stays under 0.1,
// where a mirrored or mis-scaled spot gives 0.5 to 1).
TEST(WaveOptics, AgreesWithTheRayTracerOnASmoothPatch) {
    MicropatchOptions po;
    po.map = PatchMap::separable;
    Gaussian kernel;
    kernel.mean_mm = Eigen::Vector2d(3.0, -2.0);
    kernel.cov_mm2 << 1.0, 0.2, 0.2, 0.6;
    const Micropatch patch = designMicropatch(kernel, Eigen::Vector2d::Zero(), po);
    const WallGrid wall = grid(kernel.mean_mm, 4.0, 0.2);

    TraceOptions to;
    to.photons = 1'000'000;
    to.wall = wall;
    const TraceResult ray = tracePhotons(patch.surface, to);

    WaveOptions wo;
    wo.window_origin_mm = patch.surface.origin_mm;
    wo.window_size_mm = Eigen::Vector2d(patch.surface.widthMm(), patch.surface.heightMm());
    wo.wall = wall;
    const WaveResult wave = propagateWave(patch.surface, wo);
    EXPECT_EQ(wave.aliased_share, 0.0);
    EXPECT_LE(wave.pitch_mm, wave.required_pitch_mm);

    const Moments a = moments(ray.irradiance, wall), b = moments(wave.irradiance, wall);
    EXPECT_NEAR(a.power / ray.accounting.traced_power, b.power / wave.window_power_mm2, 0.01);
    EXPECT_NEAR((a.mean - b.mean).norm(), 0.0, 0.02);
    EXPECT_LT((a.cov - b.cov).norm() / a.cov.norm(), 0.03);
    double tv = 0.0;
    for (std::size_t k = 0; k < ray.irradiance.pixels.size(); ++k)
        tv += std::abs(ray.irradiance.pixels[k] / (a.power / (0.2 * 0.2)) -
                       wave.irradiance.pixels[k] / (b.power / (0.2 * 0.2)));
    EXPECT_LT(0.5 * tv, 0.1);
}

// Too coarse a pitch: the light the transform cannot carry is dropped and
// reported, never folded back onto the wall. A steep prism (g = 0.4: 49 mm
// across at 250 mm) sampled at 5 um, whose transform spans only +-11 mm at
// 450 nm, loses it all; the automatic pitch carries it all to Snell's spot.
TEST(WaveOptics, TooCoarseAPitchDropsAndReportsTheLightItCannotCarry) {
    const Surface prism = face(100, 0.01, 2.0, 0.4, 0.0, {0.5, 0.5});
    WaveOptions o;
    o.window_origin_mm = Eigen::Vector2d(0.3, 0.3);
    o.window_size_mm = Eigen::Vector2d(0.4, 0.4);
    o.wavelengths_nm = {450.0};
    o.wall = grid({0.5, 0.5}, 10.0, 0.1);
    o.pitch_mm = 0.005;
    const WaveResult coarse = propagateWave(prism, o);
    EXPECT_EQ(coarse.aliased_share, 1.0);
    EXPECT_EQ(coarse.on_wall_power_mm2, 0.0);
    EXPECT_LT(coarse.required_pitch_mm, 0.0025);

    // g = 0.4 is far from paraxial: the thin element's (n - 1) g z is 2.7 mm
    // short of Snell's 51.3 mm here; the spot sits where the thin element says.
    const double thin = (kEta - 1.0) * 0.4 * 248.0;
    o.pitch_mm = 0.0;
    o.wall = grid({0.5 + thin, 0.5}, 3.0, 0.1);
    const WaveResult fine = propagateWave(prism, o);
    EXPECT_EQ(fine.aliased_share, 0.0);
    EXPECT_LE(fine.pitch_mm, fine.required_pitch_mm);
    EXPECT_NEAR(fine.on_wall_power_mm2 / fine.window_power_mm2, 1.0, 0.05);
    EXPECT_NEAR(moments(fine.irradiance, fine.wall).mean.x() - 0.5, thin, 0.05);

    // A cap on the transform: the part it cannot carry, dropped.
    o.max_samples = 64;
    o.wall = grid({0.5, 0.5}, 10.0, 1.0);
    EXPECT_GT(propagateWave(prism, o).aliased_share, 0.99);
}

// Light kept in the designed spot: the designed patch keeps 0.99 of what
// reaches the grid; the same patch with 2 um of height noise at 0.05 mm (an
// optically rough face, §8) keeps little of it; with 0.02 um nearly all.
TEST(WaveOptics, RoughnessOfMicronsEmptiesTheDesignedSpot) {
    MicropatchOptions po;
    po.map = PatchMap::separable;
    Gaussian kernel;
    kernel.mean_mm = Eigen::Vector2d(-2.0, 1.0);
    kernel.cov_mm2 << 0.5, 0.0, 0.0, 0.5;
    const Micropatch patch = designMicropatch(kernel, Eigen::Vector2d::Zero(), po);
    WaveOptions wo;
    wo.window_origin_mm = patch.surface.origin_mm;
    wo.window_size_mm = Eigen::Vector2d(patch.surface.widthMm(), patch.surface.heightMm());
    wo.wall = grid(kernel.mean_mm, 4.0, 0.1);
    wo.wavelengths_nm = {500.0, 600.0};
    wo.pitch_mm = 0.002;
    const WaveResult designed = propagateWave(patch.surface, wo);
    const std::vector<std::uint8_t> spot = designedSpot(designed.irradiance);
    const double own = lightKept(designed.irradiance, spot, 0.1, designed.window_power_mm2);
    EXPECT_NEAR(own, 0.99 * designed.on_wall_power_mm2 / designed.window_power_mm2, 0.002);
    EXPECT_GT(own, 0.95);

    auto roughened = [&](double amplitude_mm) {
        Surface s = patch.surface;
        Rng rng(7);
        for (float& t : s.thickness_mm) t += static_cast<float>(amplitude_mm * (2.0 * rng.uniform() - 1.0));
        return lightKept(propagateWave(s, wo).irradiance, spot, 0.1, designed.window_power_mm2);
    };
    EXPECT_LT(roughened(0.002), 0.3);
    EXPECT_GT(roughened(0.00002), 0.97);
}

TEST(PatchWaveCheck, SamplesRowsAndColumnsAndComparesTheSameWindows) {
    PatchGrid grid;
    grid.rows = grid.cols = 64;
    const std::vector<int> cells = samplePatchCells(grid, 8);
    ASSERT_EQ(cells.size(), 8u);
    std::set<int> rows, cols;
    for (int c : cells) rows.insert(c / 64), cols.insert(c % 64);
    EXPECT_EQ(rows.size(), 8u);
    EXPECT_GE(cols.size(), 6u);
    grid.rows = grid.cols = 1;
    EXPECT_EQ(samplePatchCells(grid, 4), std::vector<int>{0});
    EXPECT_THROW(samplePatchCells(grid, 0), InputError);

    // A 2 x 2 lens of gentle lenslets; the "milled" copy 2 um rough keeps
    // less of each cell's light than the designed one.
    Surface designed = face(280, 0.02, 3.0, 0.0);
    for (int j = 0; j < 280; ++j)
        for (int i = 0; i < 280; ++i) {
            const Eigen::Vector2d q = designed.sampleMm(i, j);
            const double u = std::fmod(q.x(), 2.8) - 1.4, v = std::fmod(q.y(), 2.8) - 1.4;
            designed.at(i, j) = static_cast<float>(3.0 + 0.02 * q.x() - (u * u + v * v) / (2.0 * 400.0 * 0.49));
        }
    Surface milled = designed;
    Rng rng(3);
    for (float& t : milled.thickness_mm) t += static_cast<float>(0.002 * (2.0 * rng.uniform() - 1.0));
    grid.rows = grid.cols = 2;
    grid.patch_mm = 2.8;
    PatchWaveOptions o;
    o.patches = 2;
    o.wave.wavelengths_nm = {550.0};
    o.wave.wall.pixel_mm = 0.1;
    const PatchWaveCheck check = checkPatchesByWave(designed, milled, grid, o);
    ASSERT_EQ(check.patches.size(), 2u);
    for (const PatchWave& p : check.patches) {
        EXPECT_GT(p.designed_kept, 0.97);
        EXPECT_LT(p.milled_kept, 0.5);
        EXPECT_EQ(p.milled.wall.origin_mm, p.designed.wall.origin_mm);
    }
    EXPECT_NEAR(check.mean_designed_kept, 0.5 * (check.patches[0].designed_kept + check.patches[1].designed_kept),
                1e-12);
    EXPECT_EQ(checkPatchesByWave(designed, designed, grid, o).mean_milled_kept, check.mean_designed_kept);
    // A face per window, and a second one: the same windows on the same wall, so the same
    // face given as both gives the same figures, bit for bit.
    const MilledWindow whole = [&](const Eigen::Vector2d&, const Eigen::Vector2d&) { return milled; };
    const PatchWaveCheck both = checkPatchesByWave(designed, whole, grid, o, whole);
    ASSERT_EQ(both.patches.size(), 2u);
    for (const PatchWave& p : both.patches) {
        ASSERT_TRUE(p.alternative.has_value());
        EXPECT_EQ(p.alternative_kept, p.milled_kept);
    }
    EXPECT_EQ(both.mean_milled_kept, check.mean_milled_kept);
    EXPECT_EQ(both.mean_alternative_kept, check.mean_milled_kept);
    EXPECT_FALSE(check.patches[0].alternative.has_value());
}

TEST(DesignedSpot, HoldsTheShareWithTheFewestPixels) {
    Image im(5, 1);
    im.pixels = {1, 10, 3, 5, 1};
    const std::vector<std::uint8_t> spot = designedSpot(im, 0.9);
    EXPECT_EQ(spot, (std::vector<std::uint8_t>{0, 1, 1, 1, 0}));
    EXPECT_DOUBLE_EQ(lightKept(im, spot, 0.5, 18.0 * 0.25), 1.0);
    EXPECT_EQ(designedSpot(im, 1.0), (std::vector<std::uint8_t>{1, 1, 1, 1, 1}));
    EXPECT_THROW(designedSpot(Image(3, 3), 0.99), InputError);
    EXPECT_THROW(designedSpot(im, 0.0), InputError);
    EXPECT_THROW(lightKept(im, std::vector<std::uint8_t>(4, 1), 0.5, 1.0), InputError);
}

// The finest wall pixel a window reaches at the transform's cap: that one fits, a finer one
// (without the 10 % room and then some) is refused; the cap itself does not enter.
TEST(WaveOptics, FinestWallPixelFitsTheCapAndAFinerOneDoesNot) {
    const Surface slab = face(150, 0.02, 1.0, 0.0);  // 3 mm
    WaveOptions o;
    o.window_origin_mm = Eigen::Vector2d(0.1, 0.1);
    o.window_size_mm = Eigen::Vector2d(2.8, 2.8);
    o.wavelengths_nm = {450.0, 650.0};
    for (int cap : {256, 512}) {
        o.max_samples = cap;
        o.pitch_mm = 2.8 / cap;  // at the cap
        const double finest = finestWallPixelMm(o, 2.8, slab.distance_mm);
        EXPECT_NEAR(finest, 1.1 * 2.0 * 650e-6 * slab.distance_mm / 2.8, 1e-15);
        o.wall.pixel_mm = finest;
        EXPECT_NO_THROW(propagateWave(slab, o)) << cap;
        o.wall.pixel_mm = finest / 1.3;
        EXPECT_THROW(propagateWave(slab, o), InputError) << cap;
    }
    o.wavelengths_nm.clear();
    EXPECT_THROW(finestWallPixelMm(o, 2.8, slab.distance_mm), InputError);
}

TEST(WaveOptics, RefusesBadInput) {
    const Surface slab = face(50, 0.02, 1.0, 0.0);
    WaveOptions o;
    o.window_origin_mm = Eigen::Vector2d(0.2, 0.2);
    o.window_size_mm = Eigen::Vector2d(0.5, 0.5);
    o.wall.pixel_mm = 0.1;
    EXPECT_NO_THROW(propagateWave(slab, o));
    auto bad = [&](auto change) {
        WaveOptions b = o;
        change(b);
        EXPECT_THROW(propagateWave(slab, b), InputError);
    };
    bad([](WaveOptions& b) { b.window_size_mm.x() = 0.0; });
    bad([](WaveOptions& b) { b.window_origin_mm.x() = 0.7; });  // reaches past the 1 mm footprint
    bad([](WaveOptions& b) { b.wavelengths_nm.clear(); });
    bad([](WaveOptions& b) { b.wavelengths_nm = {-1.0}; });
    bad([](WaveOptions& b) { b.pitch_mm = -0.001; });
    bad([](WaveOptions& b) { b.distance_mm = 0.5; });     // inside the 1 mm glass
    bad([](WaveOptions& b) { b.wall.pixel_mm = 1e-5; });  // the transform would be far too large
    bad([](WaveOptions& b) { b.max_samples = 8; });
}

}  // namespace
}  // namespace caustic
