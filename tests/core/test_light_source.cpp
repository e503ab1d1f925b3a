// A light source with a size (docs/optics.md §8): the tracer's source_deg against
// closed forms. A flat slab's spot widens by the disc's blur, (D - T) tan a +
// T tan a_glass on each side (a the angular radius): its edge is a step
// convolved with that disc, its variance grows by radius^2 / 4; the power is
// all accounted for; a zero angle is today's trace, bit for bit; a vanishing
// angle, through the general path, lands where the collimated path does.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "caustic/core/lens/micropatch.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/error.h"

namespace caustic {
namespace {

constexpr double kEta = 1.49;

Surface slab(double width_mm, double t_mm) {
    Surface s = makeSlab(100, 100, width_mm / 100, t_mm);
    s.ior = kEta;
    s.distance_mm = 250.0;
    return s;
}

// The disc's blur radius on the wall for a source of angular diameter `deg`:
// straight through the slab, every ray leaves at the angle it came in.
double blurRadius(double deg, double t_mm, double D) {
    const double a = 0.5 * deg * std::numbers::pi / 180.0;
    return (D - t_mm) * std::tan(a) + t_mm * std::tan(std::asin(std::sin(a) / kEta));
}

TEST(LightSource, TheSunWidensAFlatWindowsSpotByItsDisc) {
    // Thin, so that next to no light leaves through the slab's sides (which
    // would take it from the edges and shrink the variance).
    const Surface s = slab(10.0, 0.2);
    const double rho = blurRadius(0.53, 0.2, 250.0);  // 1.16 mm
    TraceOptions o;
    o.photons = 2'000'000;
    o.source_deg = 0.53;
    o.wall.pixel_mm = 0.05;
    o.wall.nx = 320;
    o.wall.ny = 320;
    o.wall.origin_mm = Eigen::Vector2d(5.0 - 8.0, 5.0 - 8.0);
    const TraceResult r = tracePhotons(s, o);
    // Energy: every photon's power in one bin, and all on this wall.
    const PhotonAccounting& a = r.accounting;
    EXPECT_NEAR(a.on_image_power + a.off_image_power + a.total_internal_reflection_power + a.lost_power, a.traced_power,
                1e-9 * a.traced_power);
    EXPECT_NEAR(a.on_image_power, 100.0, 0.01);
    EXPECT_EQ(a.off_image + a.total_internal_reflection, 0);
    // Moments: the square's W^2 / 12 plus a uniform disc's rho^2 / 4.
    EXPECT_NEAR(r.mean_mm.x(), 5.0, 0.002);
    EXPECT_NEAR(r.mean_mm.y(), 5.0, 0.002);
    EXPECT_NEAR(r.cov_mm2(0, 0) - 100.0 / 12.0, rho * rho / 4.0, 0.01 * rho * rho / 4.0);
    EXPECT_NEAR(r.cov_mm2(1, 1) - 100.0 / 12.0, rho * rho / 4.0, 0.01 * rho * rho / 4.0);
    // The profile across x, averaged over the rows of y in [1, 9] (50
    // photons a pixel): 1 well inside, 1/2 at the edge (+0.014 half a pixel
    // inside: the disc's profile is 2 / (pi rho) there), 0 beyond the edge plus
    // the radius (and one pixel of splat).
    auto at = [&](double x) {
        const int col = static_cast<int>((x - r.wall.origin_mm.x()) / o.wall.pixel_mm);
        double sum = 0.0;
        int rows = 0;
        for (int row = 0; row < r.irradiance.height; ++row) {
            const double y = r.wall.origin_mm.y() + r.wall.heightMm() - (row + 0.5) * o.wall.pixel_mm;
            if (y < 1.0 || y > 9.0) continue;
            sum += r.irradiance.at(col, row);
            ++rows;
        }
        return sum / rows;
    };
    EXPECT_NEAR(at(5.0), 1.0, 0.02);
    EXPECT_NEAR(at(10.0 - 0.025), 0.5 + 0.025 * 2 / (M_PI * rho), 0.02);
    EXPECT_NEAR(at(0.0 + 0.025), 0.5 + 0.025 * 2 / (M_PI * rho), 0.02);
    EXPECT_GT(at(10.0 + 0.8 * rho), 0.0);
    EXPECT_EQ(at(10.0 + rho + 0.1), 0.0);
    EXPECT_EQ(at(0.0 - rho - 0.1), 0.0);
}

TEST(LightSource, ZeroAngleIsTodaysTraceBitForBit) {
    const Surface s = slab(4.0, 2.0);
    TraceOptions o;
    o.photons = 200'000;
    o.seed = 11;
    const TraceResult before = tracePhotons(s, o);
    o.source_deg = 0.0;
    const TraceResult after = tracePhotons(s, o);
    EXPECT_EQ(before.irradiance.pixels, after.irradiance.pixels);
    EXPECT_EQ(before.mean_mm, after.mean_mm);
}

// A micropatch through the general path at a vanishing angle lands where the
// collimated path puts it (the same start points, the ray met by Newton instead
// of the closed form), and under the sun its kernel's covariance grows by the
// disc's rho^2 / 4 while its mean stays. The patch is a converging lens of
// magnification m ~ -2.6: a tilt theta also moves the ray's exit point by
// T theta / n, which the patch magnifies, so the blur is
// theta ((D - T) + (T / n)(1 + m)) rather than theta ((D - T) + T / n): 5 % less
// in x at the default 3 mm of glass. On 0.2 mm of glass that term is 0.3 %.
TEST(LightSource, AMicropatchUnderTheSunKeepsItsMeanAndGrowsByTheDisc) {
    MicropatchOptions po;
    po.base_thickness_mm = 0.2;
    Gaussian kernel;
    kernel.mean_mm = Eigen::Vector2d(4.0, -3.0);
    kernel.cov_mm2 << 1.2, 0.3, 0.3, 0.5;
    const Micropatch p = designMicropatch(kernel, Eigen::Vector2d::Zero(), po);
    TraceOptions o;
    o.photons = 400'000;
    const TraceResult collimated = tracePhotons(p.surface, o);
    o.source_deg = 1e-9;
    const TraceResult tiny = tracePhotons(p.surface, o);
    EXPECT_NEAR((tiny.mean_mm - collimated.mean_mm).norm(), 0.0, 1e-6);
    EXPECT_NEAR((tiny.cov_mm2 - collimated.cov_mm2).norm(), 0.0, 1e-6);
    o.source_deg = 0.53;
    const TraceResult sun = tracePhotons(p.surface, o);
    const double t = p.surface.thickness_mm[p.surface.thickness_mm.size() / 2];
    const double rho = blurRadius(0.53, t, 250.0);
    EXPECT_NEAR((sun.mean_mm - collimated.mean_mm).norm(), 0.0, 0.01);
    const Eigen::Matrix2d grown = sun.cov_mm2 - collimated.cov_mm2;
    EXPECT_NEAR(grown(0, 0), rho * rho / 4.0, 0.015 * rho * rho / 4.0);
    EXPECT_NEAR(grown(1, 1), rho * rho / 4.0, 0.015 * rho * rho / 4.0);
    EXPECT_NEAR(grown(0, 1), 0.0, 0.01);
}

TEST(LightSource, AngularDiameterFromSizeAndDistance) {
    EXPECT_NEAR(sourceAngularDiameterDeg(1392e3 * 1e3, 149.6e6 * 1e3), 0.533, 0.001);  // the sun
    EXPECT_NEAR(sourceAngularDiameterDeg(20.0, 2000.0), 0.573, 0.001);                 // a 20 mm lamp at 2 m
    EXPECT_EQ(sourceAngularDiameterDeg(0.0, 100.0), 0.0);
    EXPECT_THROW(sourceAngularDiameterDeg(-1.0, 100.0), InputError);
    EXPECT_THROW(sourceAngularDiameterDeg(1.0, 0.0), InputError);
    const Surface s = slab(4.0, 2.0);
    TraceOptions o;
    o.photons = 1000;
    o.source_deg = -0.1;
    EXPECT_THROW(tracePhotons(s, o), InputError);
    o.source_deg = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(tracePhotons(s, o), InputError);
    o.source_deg = 31.0;
    EXPECT_THROW(tracePhotons(s, o), InputError);
}

}  // namespace
}  // namespace caustic
