// The photon tracer against closed forms (docs/optics.md §6): a slab, prisms and
// mirrors, total internal reflection, a point light through a slab and off a
// steep mirror, Fresnel, units, determinism, accounting and bad input, for
// both ways of interpolating the surface; and the smooth surface against the
// bilinear one on a smooth lens and on a micropatch, whose dotted caustic the
// bilinear surface's jumping normals make.

#include <gtest/gtest.h>
#include <omp.h>

#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include <Eigen/LU>

#include "caustic/core/lens/micropatch.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/error.h"

namespace caustic {
namespace {

constexpr double kEta = 1.49;
constexpr double kD = 250.0;

// A plane T = t0 + s x (+ sy y) sampled at pixel p. With p = 1/64 mm and s,
// t0 dyadic the samples are exact floats, so the bilinear and the smooth
// surface are both exactly the plane (the tracer continues the edge cells
// linearly to the footprint's edge).
Surface plane(int nx, int ny, double p, double t0, double s, double sy = 0.0, bool reflective = false) {
    Surface out = makeSlab(nx, ny, p, t0);
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const Eigen::Vector2d c = out.sampleMm(i, j);
            out.at(i, j) = static_cast<float>(t0 + s * c.x() + sy * c.y());
        }
    out.ior = kEta;
    out.distance_mm = kD;
    out.reflective = reflective;
    return out;
}

// Smooth bumps with slopes up to about `slope`.
Surface bumpy(int n, double p, double base, double slope) {
    Surface s = makeSlab(n, n, p, base);
    const double k1 = 2 * M_PI / (0.37 * n * p), k2 = 2 * M_PI / (0.23 * n * p);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d c = s.sampleMm(i, j);
            const double t = base + 0.6 * slope / k1 * (1 + std::sin(k1 * c.x()) * std::cos(k1 * c.y())) +
                             0.4 * slope / k2 * (1 + std::sin(k2 * c.x() + 0.3 * k2 * c.y() + 1.0));
            s.at(i, j) = static_cast<float>(t);
        }
    s.ior = kEta;
    s.distance_mm = kD;
    return s;
}

double maxAbsDiff(const Image& a, const Image& b) {
    double m = 0.0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i) m = std::max(m, std::abs(double(a.pixels[i]) - b.pixels[i]));
    return m;
}

// Gauss-Legendre nodes and weights on [0, 1].
std::vector<std::array<double, 2>> gaussLegendre(int n) {
    std::vector<std::array<double, 2>> out;
    for (int i = 1; i <= n; ++i) {
        double x = std::cos(M_PI * (i - 0.25) / (n + 0.5)), dp = 0.0;
        for (int it = 0; it < 100; ++it) {
            double p0 = 1.0, p1 = x;
            for (int k = 2; k <= n; ++k) {
                const double p2 = ((2.0 * k - 1) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (x * p1 - p0) / (x * x - 1.0);
            const double step = p1 / dp;
            x -= step;
            if (std::abs(step) < 1e-15) break;
        }
        out.push_back({0.5 * (1.0 + x), 1.0 / ((1.0 - x * x) * dp * dp)});
    }
    return out;
}

// Weighted moments of landing points, for the closed-form references.
struct Moments {
    double w = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0;
    void add(double weight, const Eigen::Vector2d& p) {
        w += weight;
        x += weight * p.x();
        y += weight * p.y();
        xx += weight * p.x() * p.x();
        xy += weight * p.x() * p.y();
        yy += weight * p.y() * p.y();
    }
    Eigen::Vector2d mean() const { return {x / w, y / w}; }
    Eigen::Matrix2d cov() const {
        const Eigen::Vector2d m = mean();
        Eigen::Matrix2d c;
        c << xx / w - m.x() * m.x(), xy / w - m.x() * m.y(), xy / w - m.x() * m.y(), yy / w - m.y() * m.y();
        return c;
    }
};

// The traced landing moments against a reference: the mean within
// `mean_tol` of the reference's spread, the covariance within `cov_tol`
// (relative, Frobenius).
void expectLandingMatches(const TraceResult& r, const Moments& ref, double mean_tol, double cov_tol) {
    const Eigen::Matrix2d cov = ref.cov();
    const double spread = std::sqrt(cov.trace());
    EXPECT_NEAR(r.mean_mm.x(), ref.mean().x(), mean_tol * spread);
    EXPECT_NEAR(r.mean_mm.y(), ref.mean().y(), mean_tol * spread);
    EXPECT_NEAR((r.cov_mm2 - cov).norm() / cov.norm(), 0.0, cov_tol);
}

// Integrates f over the rectangle [x0, x1] x [y0, y1], panels x panels tiles
// of an n-point Gauss rule.
void integrateRectangle(double x0, double x1, double y0, double y1, int panels, int n,
                        const std::function<void(double, double, double)>& f) {
    const auto gl = gaussLegendre(n);
    const double hx = (x1 - x0) / panels, hy = (y1 - y0) / panels;
    for (int pi = 0; pi < panels; ++pi)
        for (int pj = 0; pj < panels; ++pj)
            for (const auto& [u, wu] : gl)
                for (const auto& [v, wv] : gl) f(x0 + (pi + u) * hx, y0 + (pj + v) * hy, wu * wv * hx * hy);
}

// Integrates f over a convex polygon: a fan of triangles, each mapped from the
// unit square (Duffy), n x n Gauss points each.
void integratePolygon(const std::vector<Eigen::Vector2d>& poly, int n,
                      const std::function<void(double, double, double)>& f) {
    const auto gl = gaussLegendre(n);
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        const Eigen::Vector2d a = poly[0], b = poly[k], c = poly[k + 1];
        const double area2 = std::abs((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
        for (const auto& [u, wu] : gl)
            for (const auto& [v, wv] : gl) {
                const Eigen::Vector2d p = a + u * (b - a) + u * v * (c - b);
                f(p.x(), p.y(), wu * wv * area2 * u);
            }
    }
}

// Sutherland-Hodgman: the convex polygon clipped to x0 <= x <= x1, y0 <= y <= y1.
std::vector<Eigen::Vector2d> clipToRectangle(std::vector<Eigen::Vector2d> poly, double x0, double x1, double y0,
                                             double y1) {
    auto clip = [&](const std::function<double(const Eigen::Vector2d&)>& inside) {
        std::vector<Eigen::Vector2d> out;
        for (std::size_t i = 0; i < poly.size(); ++i) {
            const Eigen::Vector2d p = poly[i], q = poly[(i + 1) % poly.size()];
            const double dp = inside(p), dq = inside(q);
            if (dp >= 0) out.push_back(p);
            if ((dp >= 0) != (dq >= 0)) out.push_back(p + (q - p) * (dp / (dp - dq)));
        }
        poly = out;
    };
    clip([&](const Eigen::Vector2d& p) { return p.x() - x0; });
    clip([&](const Eigen::Vector2d& p) { return x1 - p.x(); });
    clip([&](const Eigen::Vector2d& p) { return p.y() - y0; });
    clip([&](const Eigen::Vector2d& p) { return y1 - p.y(); });
    return poly;
}

void expectAccountingSums(const TraceResult& r) {
    const PhotonAccounting& a = r.accounting;
    EXPECT_EQ(a.traced, r.strata_x * r.strata_y);
    EXPECT_EQ(a.traced, a.on_image + a.off_image + a.total_internal_reflection + a.lost);
    const double sum = a.on_image_power + a.off_image_power + a.total_internal_reflection_power + a.lost_power +
                       a.fresnel_reflected_power;
    EXPECT_NEAR(sum, a.traced_power, 1e-12 * a.traced_power);
    // The image holds exactly the power of the photons that landed on it
    // (fixed-point splats; float pixels round each to 2^-24).
    double image = 0.0;
    for (float v : r.irradiance.pixels) image += v;
    image *= r.wall.pixel_mm * r.wall.pixel_mm;
    EXPECT_NEAR(image, a.on_image_power, 1e-6 * a.traced_power);
}

// The closed forms, the units, determinism and the accounting hold for either
// way of making a surface of the samples: a sampled plane is exactly a plane
// for both.
class PhotonTracerModes : public ::testing::TestWithParam<SurfaceNormals> {
  protected:
    static TraceOptions options() {
        TraceOptions o;
        o.normals = GetParam();
        return o;
    }
};

// --- Collimated light -------------------------------------------------------

TEST_P(PhotonTracerModes, SlabGivesOneInsideTheFootprint) {
    // 4 x 4 mm slab, wall = footprint at 1/8 mm: 32 x 32 pixels, 1000 x 1000
    // strata, so n = 977 photons per pixel area. Noise bound: a stratum of side
    // w adds P phi / p^2 to a pixel (P = w^2 its power, phi the clamped bilinear
    // weight), and phi varies by at most 2 w / p across it, so (Popoviciu) each
    // term has variance <= (P / p^2)^2 (w / p)^2 = n^-3; at most (2 sqrt(n) + 1)^2
    // ~ 4.1 n independent strata reach a pixel, so sigma <= 2.03 / n = 0.0021.
    // The bound is loose (uniform jitter gives a third of it); allow 3 of it.
    const Surface s = plane(256, 256, 1.0 / 64, 2.0, 0.0);
    TraceOptions o = options();
    o.photons = 1'000'000;
    o.wall.pixel_mm = 0.125;
    const TraceResult r = tracePhotons(s, o);
    ASSERT_EQ(r.irradiance.width, 32);
    ASSERT_EQ(r.irradiance.height, 32);
    EXPECT_EQ(r.wall.origin_mm, Eigen::Vector2d(0, 0));
    EXPECT_EQ(r.accounting.traced, 1'000'000);
    EXPECT_EQ(r.accounting.on_image, r.accounting.traced);
    const double n = 0.125 * 0.125 / (16.0 / 1e6);
    const double sigma_bound = (2 * std::sqrt(n) + 1) / (n * std::sqrt(n));
    double mean = 0.0;
    for (float v : r.irradiance.pixels) {
        EXPECT_NEAR(v, 1.0, 3 * sigma_bound);
        mean += v;
    }
    // Flux is conserved exactly: the edge pixels keep their full weight.
    EXPECT_NEAR(mean / r.irradiance.pixels.size(), 1.0, 1e-6);
    EXPECT_NEAR(r.accounting.traced_power, 16.0, 1e-9);
    EXPECT_NEAR(r.mean_mm.x(), 2.0, 1e-5);
    EXPECT_NEAR(r.mean_mm.y(), 2.0, 1e-5);
    EXPECT_NEAR(r.cov_mm2(0, 0), 16.0 / 12, 1e-5);
    EXPECT_NEAR(r.cov_mm2(1, 1), 16.0 / 12, 1e-5);
    EXPECT_NEAR(r.cov_mm2(0, 1), 0.0, 1e-5);
    expectAccountingSums(r);
}

TEST_P(PhotonTracerModes, MirrorSlabSendsTheFootprintBack) {
    Surface s = plane(128, 128, 1.0 / 32, 1.0, 0.0, 0.0, true);
    TraceOptions o = options();
    o.photons = 250'000;
    o.wall.pixel_mm = 0.25;
    const TraceResult r = tracePhotons(s, o);
    EXPECT_EQ(r.accounting.on_image, r.accounting.traced);
    for (float v : r.irradiance.pixels) EXPECT_NEAR(v, 1.0, 0.01);
}

// Landing offset of a prism T = t0 + s x: the ray leaves at theta_out - theta_in
// from the axis (sin theta_out = eta sin theta_in, theta_in = atan s) and
// travels D - T(x) to the wall, so x -> x + (D - t0 - s x) tan(delta): the mean
// lands at x_c + (D - t0 - s x_c) tan(delta) and the footprint shrinks by
// 1 - s tan(delta) along x. The mean of 1e6 jittered strata has a standard
// error of W |dx_wall/dx| / (sqrt(12) N) = 1.1e-6 mm; the tolerance, 1e-6 of
// the 31 mm deflection, is 28 of those.
TEST_P(PhotonTracerModes, PrismDeflectsBySnellsAngle) {
    const double t0 = 1.0, s = 0.25, w = 4.0;
    const Surface lens = plane(256, 256, 1.0 / 64, t0, s);
    TraceOptions o = options();
    o.photons = 1'000'000;
    const TraceResult r = tracePhotons(lens, o);
    const double th_in = std::atan(s), th_out = std::asin(kEta * std::sin(th_in));
    const double tan_d = std::tan(th_out - th_in);
    const double deflection = (kD - t0 - s * 2.0) * tan_d;
    EXPECT_EQ(r.accounting.off_image + r.accounting.on_image, r.accounting.traced);
    EXPECT_NEAR(r.mean_mm.x(), 2.0 + deflection, 1e-6 * deflection);
    EXPECT_NEAR(r.mean_mm.y(), 2.0, 1e-6 * deflection);
    const double sx = w * (1 - s * tan_d);
    EXPECT_NEAR(r.cov_mm2(0, 0), sx * sx / 12, 1e-5 * sx * sx);
    EXPECT_NEAR(r.cov_mm2(1, 1), w * w / 12, 1e-5 * w * w);
    EXPECT_NEAR(r.cov_mm2(0, 1), 0.0, 1e-5 * w * w);
    expectAccountingSums(r);

    // The same prism tilted along y deflects along y.
    const TraceResult ry = tracePhotons(plane(256, 256, 1.0 / 64, t0, 0.0, s), o);
    EXPECT_NEAR(ry.mean_mm.x(), 2.0, 1e-6 * deflection);
    EXPECT_NEAR(ry.mean_mm.y(), 2.0 + deflection, 1e-6 * deflection);
}

// A mirror T = t0 + s x tilts the normal by atan s toward +x, so the reflected
// ray leaves at 2 atan s and travels D + T(x) up to the wall z = +D.
TEST_P(PhotonTracerModes, MirrorWedgeReflectsAtTwiceItsAngle) {
    const double t0 = 1.0, s = 0.125, w = 4.0;
    const Surface mirror = plane(256, 256, 1.0 / 64, t0, s, 0.0, true);
    TraceOptions o = options();
    o.photons = 1'000'000;
    const TraceResult r = tracePhotons(mirror, o);
    const double tan2 = std::tan(2 * std::atan(s));
    const double deflection = (kD + t0 + s * 2.0) * tan2;
    EXPECT_NEAR(r.mean_mm.x(), 2.0 + deflection, 1e-6 * deflection);
    EXPECT_NEAR(r.mean_mm.y(), 2.0, 1e-6 * deflection);
    const double sx = w * (1 + s * tan2);
    EXPECT_NEAR(r.cov_mm2(0, 0), sx * sx / 12, 1e-5 * sx * sx);
    EXPECT_NEAR(r.cov_mm2(1, 1), w * w / 12, 1e-5 * w * w);
    EXPECT_EQ(r.accounting.total_internal_reflection, 0);
    expectAccountingSums(r);
}

// Critical slope for eta = 1.49: eta sin(atan s) = 1 at s = 0.906. A prism of
// slope 7/8 transmits everything; one of slope 1 traps everything.
TEST_P(PhotonTracerModes, SteepPrismIsAllTotalInternalReflection) {
    TraceOptions o = options();
    o.photons = 100'000;
    const TraceResult below = tracePhotons(plane(64, 64, 1.0 / 64, 1.0, 0.875), o);
    EXPECT_EQ(below.accounting.total_internal_reflection, 0);
    EXPECT_EQ(below.accounting.on_image + below.accounting.off_image, below.accounting.traced);
    expectAccountingSums(below);

    const TraceResult above = tracePhotons(plane(64, 64, 1.0 / 64, 1.0, 1.0), o);
    EXPECT_EQ(above.accounting.total_internal_reflection, above.accounting.traced);
    EXPECT_NEAR(above.accounting.total_internal_reflection_power, above.accounting.traced_power, 1e-12);
    EXPECT_EQ(above.accounting.on_image + above.accounting.off_image + above.accounting.lost, 0);
    EXPECT_EQ(maxValue(above.irradiance), 0.0f);
    expectAccountingSums(above);
}

// Normal incidence at both faces: each transmits 4 eta / (1 + eta)^2.
TEST_P(PhotonTracerModes, FresnelOnASlabTransmitsTheNormalIncidenceFactorTwice) {
    const Surface s = plane(128, 128, 1.0 / 32, 2.0, 0.0);
    TraceOptions o = options();
    o.photons = 250'000;
    o.fresnel = true;
    o.wall.pixel_mm = 0.25;
    const TraceResult r = tracePhotons(s, o);
    const double tau = 4 * kEta / ((1 + kEta) * (1 + kEta));
    const PhotonAccounting& a = r.accounting;
    EXPECT_NEAR(a.on_image_power / a.traced_power, tau * tau, 1e-12);
    EXPECT_NEAR(a.fresnel_reflected_power / a.traced_power, 1 - tau * tau, 1e-12);
    for (float v : r.irradiance.pixels) EXPECT_NEAR(v, tau * tau, 0.01);
    expectAccountingSums(r);
    EXPECT_NEAR(fresnelTransmittance(1.0, kEta, 1.0, 1.0), tau, 1e-15);
    EXPECT_NEAR(fresnelTransmittance(kEta, 1.0, 1.0, 1.0), tau, 1e-15);
    EXPECT_EQ(fresnelTransmittance(kEta, 1.0, 0.0, 0.5), 0.0);  // grazing
}

// --- Point light --------------------------------------------------------------

// A point light above an 8 x 6 mm slab of thickness t: a ray aimed at a on
// the flat face bends into the glass at theta_g (sin theta_g = sin theta /
// eta), leaves at e = a + t tan(theta_g) u (u the direction away from the
// light's foot l) parallel to its incoming direction, and lands at
// e + (D - t) (rho_a / h) u. Rays that reach the side first are lost. The
// reference integrates over the exit points e in the footprint (with the light's
// foot inside it, every exit point comes from an aim point inside it too):
// rho_e = phi(rho_a) = rho_a + t tan(theta_g(rho_a)) is inverted by Newton, and
// da = rho_a / (rho_e phi'(rho_a)) de. The flat-face irradiance is (r_c / r)^3.

// Flat-face irradiance (r_c / r)^3 of a point light, normalised at the centre
// of the w x hgt footprint.
double pointIrradiance(const Eigen::Vector3d& light, double w, double hgt, const Eigen::Vector2d& a) {
    const double rc = (Eigen::Vector3d(w / 2, hgt / 2, 0) - light).norm();
    return std::pow(rc / (Eigen::Vector3d(a.x(), a.y(), 0) - light).norm(), 3);
}

// The slab's exit-space integral, over exit points in [0, w] x [0, hgt].
Moments slabExitReference(double w, double hgt, double t, const Eigen::Vector3d& light) {
    const Eigen::Vector2d l = light.head<2>();
    const double h = light.z();
    Moments ref;
    integrateRectangle(0, w, 0, hgt, 8, 16, [&](double x, double y, double dw) {
        const Eigen::Vector2d e(x, y);
        const double rho_e = (e - l).norm();
        const Eigen::Vector2d u = (e - l) / rho_e;
        double rho = rho_e, dphi = 1.0;
        for (int it = 0; it < 50; ++it) {
            const double r3 = std::pow(std::hypot(rho, h), 3);
            const double sg = rho / std::hypot(rho, h) / kEta, cg = std::sqrt(1 - sg * sg);
            dphi = 1 + t * h * h / (kEta * r3 * cg * cg * cg);
            const double step = (rho + t * sg / cg - rho_e) / dphi;
            rho -= step;
            if (std::abs(step) < 1e-15 * rho_e) break;
        }
        const double jac = rho / (rho_e * dphi);
        ref.add(dw * jac * pointIrradiance(light, w, hgt, l + rho * u), e + (kD - t) * (rho / h) * u);
    });
    return ref;
}

TEST_P(PhotonTracerModes, PointLightThroughASlabLandsWhereTheClosedFormSays) {
    const double w = 8.0, hgt = 6.0, t = 4.0;
    const Eigen::Vector3d light(3.0, 2.5, 20.0);
    const Surface s = plane(256, 192, 1.0 / 32, t, 0.0);
    TraceOptions o = options();
    o.photons = 1'000'000;
    o.point_light = true;
    o.light_mm = light;
    const TraceResult r = tracePhotons(s, o);

    const Eigen::Vector2d l = light.head<2>();
    const double h = light.z();
    double traced = 0.0;
    integrateRectangle(0, w, 0, hgt, 8, 16, [&](double x, double y, double dw) {
        traced += dw * pointIrradiance(light, w, hgt, Eigen::Vector2d(x, y));
    });
    const Moments ref = slabExitReference(w, hgt, t, light);

    const PhotonAccounting& a = r.accounting;
    EXPECT_NEAR(a.traced_power, traced, 1e-6 * traced);
    // The light lands off the 8 x 6 mm wall grid; only the side loses any.
    EXPECT_EQ(a.total_internal_reflection, 0);
    EXPECT_GT(a.lost, 0);
    // Stratified sampling of the lost strip's edge: ~sqrt(4000) boundary
    // strata decide, a relative noise near 1.5e-5 in the kept power and the
    // moments; tolerances are about 10 of that.
    const double kept = (a.on_image_power + a.off_image_power) / a.traced_power;
    EXPECT_NEAR(kept, ref.w / traced, 2e-4);
    expectLandingMatches(r, ref, 2e-4, 4e-4);
    // Without the glass the rays would land elsewhere: a check with teeth.
    Moments no_glass;
    integrateRectangle(0, w, 0, hgt, 8, 16, [&](double x, double y, double dw) {
        const Eigen::Vector2d e(x, y);
        no_glass.add(dw * pointIrradiance(light, w, hgt, e), e + kD / h * (e - l));
    });
    EXPECT_GT((no_glass.cov() - ref.cov()).norm() / ref.cov().norm(), 20 * 4e-4);
    expectAccountingSums(r);
}

// A piece of a larger slab, lit from beside it: with the emission margin the
// piece's milled face also receives the light that entered through the flat
// face to its left, so the light leaving it is the whole exit-space integral
// over its footprint (the rays travel at most 2.1 mm sideways in the glass;
// the margin is 4). Without the margin a strip along the left edge stays dark.
TEST_P(PhotonTracerModes, EmissionMarginLightsAPieceOfALargerLens) {
    const double w = 8.0, hgt = 6.0, t = 4.0;
    const Eigen::Vector3d light(-10.0, 2.5, 20.0);
    const Surface s = plane(256, 192, 1.0 / 32, t, 0.0);
    TraceOptions o = options();
    o.photons = 1'000'000;
    o.point_light = true;
    o.light_mm = light;
    o.emission_margin_mm = 4.0;
    const TraceResult r = tracePhotons(s, o);
    const Moments ref = slabExitReference(w, hgt, t, light);
    const PhotonAccounting& a = r.accounting;
    double traced = 0.0;
    integrateRectangle(-4, w + 4, -4, hgt + 4, 8, 16, [&](double x, double y, double dw) {
        traced += dw * pointIrradiance(light, w, hgt, Eigen::Vector2d(x, y));
    });
    EXPECT_NEAR(a.traced_power, traced, 1e-6 * traced);
    const double kept = a.on_image_power + a.off_image_power;
    EXPECT_NEAR(kept / ref.w, 1.0, 5e-4);
    expectLandingMatches(r, ref, 5e-4, 1e-3);
    expectAccountingSums(r);

    o.emission_margin_mm = 0.0;
    const TraceResult alone = tracePhotons(s, o);
    EXPECT_LT(alone.accounting.on_image_power + alone.accounting.off_image_power, 0.9 * kept);
    o.emission_margin_mm = -1.0;
    EXPECT_THROW(tracePhotons(s, o), InputError);
}

// A point light above a prism T = t0 + s x, through the glass by Newton's
// iteration (max|grad T| |d_xy| / |d_z| is about 0.05). Refraction at the flat
// face keeps each ray in the vertical plane through the light, so an exit point
// e lies on the ray from the light's foot l through the aim point a, with
// rho_e = rho_a + T(e) tan(theta_g(rho_a)): for each e, a 1-D Newton solve.
// Along that ray d rho_e / d rho_a = (1 + T dtan/drho) / (1 - (grad T . u) tan),
// and da = rho_a / (rho_e d rho_e / d rho_a) de. The exit refraction is done
// here with the vector form of Snell's law.
TEST_P(PhotonTracerModes, PointLightThroughAPrismLandsWhereTheClosedFormSays) {
    const double w = 8.0, hgt = 6.0, t0 = 1.0, s = 0.25;
    const Eigen::Vector3d light(3.0, 2.5, 20.0);
    const Surface lens = plane(256, 192, 1.0 / 32, t0, s);
    TraceOptions o = options();
    o.photons = 1'000'000;
    o.point_light = true;
    o.light_mm = light;
    const TraceResult r = tracePhotons(lens, o);

    const Eigen::Vector2d l = light.head<2>();
    const double h = light.z();
    const double rc = (Eigen::Vector3d(w / 2, hgt / 2, 0) - light).norm();
    const Eigen::Vector3d n = Eigen::Vector3d(s, 0, 1).normalized();
    double traced = 0.0;
    integrateRectangle(0, w, 0, hgt, 8, 16, [&](double x, double y, double dw) {
        traced += dw * std::pow(rc / (Eigen::Vector3d(x, y, 0) - light).norm(), 3);
    });
    Moments ref;
    integrateRectangle(0, w, 0, hgt, 8, 16, [&](double x, double y, double dw) {
        const Eigen::Vector2d e(x, y);
        const double te = t0 + s * x, rho_e = (e - l).norm();
        const Eigen::Vector2d u = (e - l) / rho_e;
        double rho = rho_e, sg = 0, cg = 1, dtan = 0;
        for (int it = 0; it < 50; ++it) {
            const double rr = std::hypot(rho, h);
            sg = rho / rr / kEta;
            cg = std::sqrt(1 - sg * sg);
            dtan = h * h / (kEta * rr * rr * rr * cg * cg * cg);
            const double step = (rho + te * sg / cg - rho_e) / (1 + te * dtan);
            rho -= step;
            if (std::abs(step) < 1e-15 * rho_e) break;
        }
        const double drho = (1 + te * dtan) / (1 - s * u.x() * sg / cg);
        const Eigen::Vector3d d(sg * u.x(), sg * u.y(), -cg);
        const double cos_i = -n.dot(d), k = 1 - kEta * kEta * (1 - cos_i * cos_i);
        ASSERT_GT(k, 0.0);
        const Eigen::Vector3d out = kEta * d + (kEta * cos_i - std::sqrt(k)) * n;
        const double weight = std::pow(rc / std::hypot(rho, h), 3) * rho / (rho_e * drho);
        ref.add(dw * weight, e + (kD - te) / -out.z() * out.head<2>());
    });

    const PhotonAccounting& a = r.accounting;
    EXPECT_NEAR(a.traced_power, traced, 1e-6 * traced);
    EXPECT_EQ(a.total_internal_reflection, 0);
    EXPECT_GT(a.lost, 0);
    const double kept = (a.on_image_power + a.off_image_power) / a.traced_power;
    EXPECT_NEAR(kept, ref.w / traced, 2e-4);
    expectLandingMatches(r, ref, 2e-4, 4e-4);
    expectAccountingSums(r);
}

// A steep mirror, z = -T = x - 4 (T = 4 - x), lit from far to the -x side at
// about 50 degrees: max|grad T| |d_xy| / |d_z| = 1.2, so the intersection is
// found by marching. Each ray meets the plane where sigma (d_z - s d_x) =
// s x - t0 and reflects about n = (-1, 0, 1) / sqrt 2. The valid aim points are
// the footprint clipped by the preimage of the footprint (a central projection
// between planes keeps it a quadrilateral), integrated exactly.
TEST_P(PhotonTracerModes, PointLightOffASteepMirrorMarchesToTheRightPoint) {
    const double w = 4.0, hgt = 2.0, t0 = 4.0, slope = -1.0;
    const Eigen::Vector3d light(-150.0, 0.7, 125.0);
    const Surface mirror = plane(64, 32, 1.0 / 16, t0, slope, 0.0, true);
    TraceOptions o = options();
    o.photons = 250'000;
    o.point_light = true;
    o.light_mm = light;
    const TraceResult r = tracePhotons(mirror, o);

    const double rc = (Eigen::Vector3d(w / 2, hgt / 2, 0) - light).norm();
    auto weight = [&](const Eigen::Vector3d& a) { return std::pow(rc / (a - light).norm(), 3); };
    const Eigen::Vector3d n = Eigen::Vector3d(slope, 0, 1).normalized();  // (dT/dx, dT/dy, 1)
    auto land = [&](const Eigen::Vector3d& a) {
        const Eigen::Vector3d d = (a - light).normalized();
        const double sigma = (-slope * a.x() - t0) / (d.z() + slope * d.x());
        const Eigen::Vector3d hit = a + sigma * d;
        const Eigen::Vector3d out = d - 2 * d.dot(n) * n;
        return Eigen::Vector2d((hit + (kD - hit.z()) / out.z() * out).head<2>());
    };
    // Preimage of the footprint's corners: the line from the light through the
    // mirror point (c, -T(c)) meets z = 0.
    std::vector<Eigen::Vector2d> quad;
    for (const Eigen::Vector2d& c :
         {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(w, hgt), Eigen::Vector2d(0, hgt)}) {
        const Eigen::Vector3d m(c.x(), c.y(), -(t0 + slope * c.x()));
        quad.push_back((light + (m - light) * (light.z() / (light.z() - m.z()))).head<2>());
    }
    const auto valid = clipToRectangle(quad, 0, w, 0, hgt);
    ASSERT_GE(valid.size(), 3u);
    Moments ref;
    integratePolygon(valid, 24, [&](double x, double y, double dw) {
        const Eigen::Vector3d a(x, y, 0);
        ref.add(dw * weight(a), land(a));
    });
    double traced = 0.0;
    integrateRectangle(0, w, 0, hgt, 4, 16,
                       [&](double x, double y, double dw) { traced += dw * weight(Eigen::Vector3d(x, y, 0)); });

    const PhotonAccounting& a = r.accounting;
    EXPECT_NEAR(a.traced_power, traced, 1e-6 * traced);
    EXPECT_GT(a.lost, 0);  // off the far edges in y
    const double kept = (a.on_image_power + a.off_image_power) / a.traced_power;
    EXPECT_NEAR(kept, ref.w / traced, 5e-4);
    expectLandingMatches(r, ref, 5e-4, 1e-3);
    expectAccountingSums(r);
}

// --- Units, determinism, accounting ------------------------------------------

TraceResult traceScaled(const Surface& mm, TraceOptions o, double k) {
    Surface s = mm;
    s.pixel_mm *= k;
    s.origin_mm *= k;
    s.distance_mm *= k;
    s.base_thickness_mm *= k;
    for (float& t : s.thickness_mm) t = static_cast<float>(t * k);
    o.light_mm *= k;
    o.wall.origin_mm *= k;
    o.wall.pixel_mm *= k;
    return tracePhotons(s, o);
}

TEST_P(PhotonTracerModes, TheSameGeometryInMetresGivesTheSameImage) {
    Surface lens = bumpy(96, 0.05, 0.0, 0.1);
    lens.origin_mm = Eigen::Vector2d(-1.0, 2.0);
    for (bool point : {false, true}) {
        TraceOptions o = options();
        o.photons = 200'000;
        o.point_light = point;
        o.light_mm = Eigen::Vector3d(0.5, 3.0, 40.0);
        o.fresnel = true;
        o.wall = WallGrid{Eigen::Vector2d(-8.0, -4.0), 0.25, 48, 56};
        const TraceResult mm = tracePhotons(lens, o);
        // A power of two scales every double and float exactly: any absolute
        // constant in the tracer would show up as a different bit.
        const double k2 = std::ldexp(1.0, -10);
        const TraceResult bin = traceScaled(lens, o, k2);
        EXPECT_EQ(bin.irradiance.pixels, mm.irradiance.pixels) << "point light: " << point;
        EXPECT_EQ(bin.mean_mm, mm.mean_mm * k2);
        EXPECT_EQ(bin.cov_mm2, mm.cov_mm2 * k2 * k2);
        EXPECT_EQ(bin.accounting.on_image, mm.accounting.on_image);
        // Metres: 1e-3 rounds each float thickness (relative 6e-8 of T <= 0.3 mm,
        // i.e. 1e-6 of a sample-to-sample step of 0.005 mm), which moves the
        // landing points by ~1e-6 x 25 mm = 2.5e-5 mm, 2.5e-4 of a wall pixel
        // at most (5e-6 of the peak here).
        const TraceResult m = traceScaled(lens, o, 1e-3);
        EXPECT_LT(maxAbsDiff(m.irradiance, mm.irradiance), 1e-4 * maxValue(mm.irradiance)) << "point light: " << point;
        EXPECT_LT((m.mean_mm / 1e-3 - mm.mean_mm).norm(), 1e-6 * std::sqrt(mm.cov_mm2.trace()));
        EXPECT_LT((m.cov_mm2 / 1e-6 - mm.cov_mm2).norm(), 1e-6 * mm.cov_mm2.norm());
        EXPECT_EQ(m.accounting.traced, mm.accounting.traced);
        EXPECT_NEAR(m.accounting.on_image_power / 1e-6, mm.accounting.on_image_power,
                    1e-5 * mm.accounting.on_image_power);
    }
}

TEST_P(PhotonTracerModes, SameSeedSameBitsOnAnyThreadCount) {
    const Surface lens = bumpy(128, 0.05, 0.5, 0.15);
    for (bool point : {false, true}) {
        TraceOptions o = options();
        o.photons = 300'000;
        o.point_light = point;
        o.light_mm = Eigen::Vector3d(3.0, 3.0, 30.0);
        o.fresnel = true;
        o.seed = 7;
        const int threads = omp_get_max_threads();
        omp_set_num_threads(1);
        const TraceResult one = tracePhotons(lens, o);
        omp_set_num_threads(3);
        const TraceResult three = tracePhotons(lens, o);
        omp_set_num_threads(threads);
        const TraceResult again = tracePhotons(lens, o);
        EXPECT_EQ(one.irradiance.pixels, three.irradiance.pixels);
        EXPECT_EQ(one.irradiance.pixels, again.irradiance.pixels);
        EXPECT_EQ(one.mean_mm, three.mean_mm);
        EXPECT_EQ(one.cov_mm2, three.cov_mm2);
        EXPECT_EQ(one.accounting.on_image_power, three.accounting.on_image_power);
        EXPECT_EQ(one.accounting.lost, three.accounting.lost);
        // Called from inside another parallel region (a loop over patches),
        // the trace runs on one thread each and gives the same bits.
        std::vector<TraceResult> nested(2);
#pragma omp parallel for num_threads(2)
        for (int k = 0; k < 2; ++k) nested[k] = tracePhotons(lens, o);
        for (const TraceResult& n : nested) {
            EXPECT_EQ(n.irradiance.pixels, one.irradiance.pixels);
            EXPECT_EQ(n.cov_mm2, one.cov_mm2);
        }
        o.seed = 8;
        const TraceResult other = tracePhotons(lens, o);
        EXPECT_NE(other.irradiance.pixels, one.irradiance.pixels);
        EXPECT_NEAR(sum(other.irradiance), sum(one.irradiance), 0.01 * sum(one.irradiance));
    }
}

TEST_P(PhotonTracerModes, EveryPhotonIsAccountedFor) {
    // Steep bumps (TIR where the slope passes 0.9), a wall smaller than the
    // caustic, and a point light close enough to lose rays through the sides.
    const Surface lens = bumpy(128, 0.05, 0.2, 1.3);
    for (bool point : {false, true}) {
        TraceOptions o = options();
        o.photons = 200'000;
        o.point_light = point;
        o.light_mm = Eigen::Vector3d(2.0, 4.0, 15.0);
        o.fresnel = true;
        o.wall = WallGrid{Eigen::Vector2d(-2.0, -1.0), 0.2, 40, 35};
        const TraceResult r = tracePhotons(lens, o);
        const PhotonAccounting& a = r.accounting;
        EXPECT_GT(a.on_image, 0);
        EXPECT_GT(a.off_image, 0);
        EXPECT_GT(a.total_internal_reflection, 0);
        if (point) {
            EXPECT_GT(a.lost, 0);
        } else {
            EXPECT_NEAR(a.traced_power, 6.4 * 6.4, 1e-9);
        }
        EXPECT_GT(a.fresnel_reflected_power, 0.0);
        EXPECT_NEAR(static_cast<double>(a.traced), 200'000.0, 2'000.0);
        expectAccountingSums(r);
    }
}

// Surfaces narrower than the smooth surface's 4 x 4 stencil take its edge
// path (ghost samples folded into the weights) everywhere, and a single sample
// along an axis is a surface constant along it: still exactly the plane. The
// landing point x + (D - t0 - g . x) k, k = o_xy / -o_z for the exit direction
// o, is affine in x: the mean lands where the footprint's centre does and the
// covariance is J diag(W^2, H^2) / 12 J^T, J = I - k g^T.
TEST_P(PhotonTracerModes, NarrowSurfacesAreExactPlanesToo) {
    struct Case {
        int nx, ny;
        double sx, sy;
    };
    for (const Case& c : {Case{1, 5, 0.0, 0.25}, Case{2, 2, 0.25, 0.0}, Case{3, 3, 0.25, 0.125}, Case{5, 1, -0.25, 0.0},
                          Case{4, 4, 0.125, -0.25}, Case{6, 3, 0.25, 0.25}}) {
        const double t0 = 1.0, p = 0.5, w = c.nx * p, h = c.ny * p;
        const Surface lens = plane(c.nx, c.ny, p, t0, c.sx, c.sy);
        TraceOptions o = options();
        o.photons = 250'000;
        const TraceResult r = tracePhotons(lens, o);
        const Eigen::Vector3d n = Eigen::Vector3d(c.sx, c.sy, 1.0).normalized(), d(0.0, 0.0, -1.0);
        const double cos_i = -n.dot(d), cos_t = std::sqrt(1.0 - kEta * kEta * (1.0 - cos_i * cos_i));
        const Eigen::Vector3d out = kEta * d + (kEta * cos_i - cos_t) * n;
        const Eigen::Vector2d k = out.head<2>() / -out.z(), g(c.sx, c.sy), centre(w / 2, h / 2);
        const Eigen::Vector2d mean = centre + (kD - t0 - g.dot(centre)) * k;
        const Eigen::Matrix2d jac = Eigen::Matrix2d::Identity() - k * g.transpose();
        const Eigen::Matrix2d cov = jac * Eigen::Vector2d(w * w / 12, h * h / 12).asDiagonal() * jac.transpose();
        const std::string what = std::to_string(c.nx) + " x " + std::to_string(c.ny);
        EXPECT_LT((r.mean_mm - mean).norm(), 1e-5 * std::max(w, h)) << what;
        EXPECT_LT((r.cov_mm2 - cov).norm(), 1e-4 * cov.norm()) << what;
        EXPECT_EQ(r.accounting.on_image + r.accounting.off_image, r.accounting.traced) << what;
        expectAccountingSums(r);
    }
}

INSTANTIATE_TEST_SUITE_P(Normals, PhotonTracerModes,
                         ::testing::Values(SurfaceNormals::bilinear, SurfaceNormals::smooth),
                         [](const ::testing::TestParamInfo<SurfaceNormals>& info) { return toString(info.param); });

// Relative L2 distance between two images over the pixels `mask` selects (all
// when empty), and the PSNR against the reference's peak.
struct ImageDistance {
    double relative_l2 = 0.0, psnr_db = 0.0;
};
ImageDistance imageDistance(const Image& traced, const std::vector<double>& reference,
                            const std::vector<bool>& mask = {}) {
    double err = 0.0, norm = 0.0, peak = 0.0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < reference.size(); ++i) {
        if (!mask.empty() && !mask[i]) continue;
        const double e = traced.pixels[i] - reference[i];
        err += e * e;
        norm += reference[i] * reference[i];
        peak = std::max(peak, reference[i]);
        ++count;
    }
    return {std::sqrt(err / norm), 10.0 * std::log10(peak * peak * count / err)};
}

// The wall position of pixel (col, row)'s centre.
Eigen::Vector2d pixelCentre(const WallGrid& w, int col, int row) {
    return w.origin_mm + Eigen::Vector2d((col + 0.5) * w.pixel_mm, w.heightMm() - (row + 0.5) * w.pixel_mm);
}

// A smooth lens whose caustic has no folds: T = t0 + r^2 / 2R + A sin(k x +
// 0.3) sin(k y), a diverging lens (three times wider on the wall) with ripples
// of 1 mm whose curvature is 30 % of the lens's. Sampled at 0.028 mm, the
// bilinear surface sends each cell's light to lines of its own, 0.084 mm apart
// on the wall; the smooth one follows the lens. The reference traces 10^6 rays
// through the lens itself (exact slopes, vector Snell) and splats them as the
// tracer does. Its outline moves with the slopes at the edge, which no
// interpolation of the samples gets exactly (the ghost samples continue the
// edge linearly), so the images are compared inside |X|, |Y| <= 3.5 mm, away
// from it (the outline lies at 4.2 +- 0.1 mm). Measured: relative L2 0.020 for
// the smooth surface (0.015 with 16 times the photons and rays: the rest is
// its curvature stepping at cell edges), 0.42 for the bilinear one.
TEST(PhotonTracer, SmoothNormalsFollowASmoothLens) {
    const int n = 100;
    const double size = 2.8, p = size / n, radius = 61.25, wave = 2 * M_PI / 1.0;
    const double ripple = 0.3 / (radius * wave * wave), t0 = 2.0;
    auto thickness = [&](double x, double y) {
        return t0 + (x * x + y * y) / (2 * radius) + ripple * std::sin(wave * x + 0.3) * std::sin(wave * y);
    };
    auto slope = [&](double x, double y) {
        return Eigen::Vector2d(x / radius + ripple * wave * std::cos(wave * x + 0.3) * std::sin(wave * y),
                               y / radius + ripple * wave * std::sin(wave * x + 0.3) * std::cos(wave * y));
    };
    Surface lens = makeSlab(n, n, p, t0, Eigen::Vector2d(-size / 2, -size / 2));
    lens.ior = kEta;
    lens.distance_mm = kD;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d c = lens.sampleMm(i, j);
            lens.at(i, j) = static_cast<float>(thickness(c.x(), c.y()));
        }
    const WallGrid wall{Eigen::Vector2d(-6.0, -6.0), 0.05, 240, 240};

    std::vector<double> reference(static_cast<std::size_t>(wall.nx) * wall.ny, 0.0);
    const int rays = 1000;
    const double power = size * size / (double(rays) * rays) / (wall.pixel_mm * wall.pixel_mm);
    auto add = [&](int col, int row, double q) {
        col = std::clamp(col, 0, wall.nx - 1);
        row = std::clamp(row, 0, wall.ny - 1);
        reference[static_cast<std::size_t>(row) * wall.nx + col] += q;
    };
    for (int b = 0; b < rays; ++b)
        for (int a = 0; a < rays; ++a) {
            const double x = -size / 2 + (a + 0.5) * size / rays, y = -size / 2 + (b + 0.5) * size / rays;
            const Eigen::Vector2d g = slope(x, y);
            const Eigen::Vector3d nrm = Eigen::Vector3d(g.x(), g.y(), 1.0).normalized(), d(0.0, 0.0, -1.0);
            const double cos_i = -nrm.dot(d), cos_t = std::sqrt(1.0 - kEta * kEta * (1.0 - cos_i * cos_i));
            const Eigen::Vector3d o = kEta * d + (kEta * cos_i - cos_t) * nrm;
            const Eigen::Vector2d land = Eigen::Vector2d(x, y) + (kD - thickness(x, y)) / -o.z() * o.head<2>();
            const double u = (land.x() - wall.origin_mm.x()) / wall.pixel_mm - 0.5;
            const double v = (wall.origin_mm.y() + wall.heightMm() - land.y()) / wall.pixel_mm - 0.5;
            ASSERT_TRUE(u > 0 && v > 0 && u < wall.nx - 1 && v < wall.ny - 1) << "the wall must hold the caustic";
            const int c = static_cast<int>(u), r = static_cast<int>(v);
            const double fu = u - c, fv = v - r;
            add(c, r, power * (1 - fu) * (1 - fv));
            add(c + 1, r, power * fu * (1 - fv));
            add(c, r + 1, power * (1 - fu) * fv);
            add(c + 1, r + 1, power * fu * fv);
        }
    std::vector<bool> inside(reference.size());
    for (int row = 0; row < wall.ny; ++row)
        for (int col = 0; col < wall.nx; ++col)
            inside[static_cast<std::size_t>(row) * wall.nx + col] =
                pixelCentre(wall, col, row).cwiseAbs().maxCoeff() <= 3.5;

    ImageDistance dist[2];
    for (SurfaceNormals mode : {SurfaceNormals::bilinear, SurfaceNormals::smooth}) {
        TraceOptions o;
        o.normals = mode;
        o.photons = 1'000'000;
        o.wall = wall;
        const TraceResult r = tracePhotons(lens, o);
        EXPECT_EQ(r.accounting.on_image, r.accounting.traced) << toString(mode);
        dist[mode == SurfaceNormals::smooth] = imageDistance(r.irradiance, reference, inside);
    }
    RecordProperty("bilinear_relative_l2", std::to_string(dist[0].relative_l2));
    RecordProperty("smooth_relative_l2", std::to_string(dist[1].relative_l2));
    EXPECT_LT(dist[1].relative_l2, 0.04);
    EXPECT_GT(dist[0].relative_l2, 5 * dist[1].relative_l2);
}

// docs/optics.md §4's prototype micropatch, designed with the default options, and
// its kernel: the traced irradiance against the kernel's truncated Gaussian
// (covariance Sigma / c(3) cut at 3 sigma: moments mu and Sigma), averaged
// over each pixel with the splat's tent. The design itself leaves a floor
// (the concentric map's folds along the diagonals, a squarish outline: no
// curl-free surface throws an exact Gaussian), which both modes share; the
// bilinear surface adds its lines and dots on top. Measured at 0.025 mm wall
// pixels: relative L2 0.245 (PSNR 25.4 dB) smooth, 0.353 (22.2 dB) bilinear;
// the covariance within 0.3 % either way.
TEST(PhotonTracer, SmoothNormalsRemoveAMicropatchsDots) {
    Gaussian kernel;
    kernel.weight = 1.0;
    kernel.mean_mm = Eigen::Vector2d(5.0, -3.0);
    kernel.cov_mm2 << 1.44, 0.3, 0.3, 0.36;
    const MicropatchOptions mo;
    const Micropatch patch = designMicropatch(kernel, Eigen::Vector2d::Zero(), mo);
    const WallGrid wall{Eigen::Vector2d(0.5, -5.5), 0.025, 360, 200};

    const double k = mo.truncation_sigmas;
    const Eigen::Matrix2d full = kernel.cov_mm2 / truncatedCovarianceFactor(k), inverse = full.inverse();
    const double area = mo.size_mm * mo.size_mm;  // the patch's power at irradiance 1
    const double peak = area / (2 * M_PI * std::sqrt(full.determinant()) * (1 - std::exp(-0.5 * k * k)));
    std::vector<double> reference(static_cast<std::size_t>(wall.nx) * wall.ny, 0.0);
    const int sub = 3;  // 6 x 6 points over the tent's support
    for (int row = 0; row < wall.ny; ++row)
        for (int col = 0; col < wall.nx; ++col) {
            const Eigen::Vector2d c = pixelCentre(wall, col, row);
            double sum = 0.0;
            for (int a = 0; a < 2 * sub; ++a)
                for (int b = 0; b < 2 * sub; ++b) {
                    const double u = (a + 0.5) / sub - 1, v = (b + 0.5) / sub - 1;
                    const Eigen::Vector2d q = c + wall.pixel_mm * Eigen::Vector2d(u, v) - kernel.mean_mm;
                    const double m2 = q.dot(inverse * q);
                    if (m2 <= k * k) sum += (1 - std::abs(u)) * (1 - std::abs(v)) * peak * std::exp(-0.5 * m2);
                }
            reference[static_cast<std::size_t>(row) * wall.nx + col] = sum / (sub * sub);
        }

    ImageDistance dist[2];
    for (SurfaceNormals mode : {SurfaceNormals::bilinear, SurfaceNormals::smooth}) {
        TraceOptions o;
        o.normals = mode;
        o.photons = 1'000'000;
        o.wall = wall;
        const TraceResult r = tracePhotons(patch.surface, o);
        EXPECT_EQ(r.accounting.on_image, r.accounting.traced) << toString(mode);
        const double sigma = std::sqrt(eigenSymmetric2(kernel.cov_mm2).lambda_min);
        EXPECT_LT((r.mean_mm - kernel.mean_mm).cwiseAbs().maxCoeff(), 0.01 * sigma) << toString(mode);
        EXPECT_LT((r.cov_mm2 - kernel.cov_mm2).norm() / kernel.cov_mm2.norm(), 0.03) << toString(mode);
        dist[mode == SurfaceNormals::smooth] = imageDistance(r.irradiance, reference);
    }
    RecordProperty("bilinear_relative_l2", std::to_string(dist[0].relative_l2));
    RecordProperty("smooth_relative_l2", std::to_string(dist[1].relative_l2));
    RecordProperty("bilinear_psnr_db", std::to_string(dist[0].psnr_db));
    RecordProperty("smooth_psnr_db", std::to_string(dist[1].psnr_db));
    EXPECT_LT(dist[1].relative_l2, 0.27);
    EXPECT_GT(dist[0].relative_l2, 1.3 * dist[1].relative_l2);
    EXPECT_GT(dist[1].psnr_db, dist[0].psnr_db + 2.0);
}

TEST(PhotonTracer, SurfaceNormalsByName) {
    EXPECT_EQ(TraceOptions{}.normals, SurfaceNormals::smooth);
    for (SurfaceNormals m : {SurfaceNormals::bilinear, SurfaceNormals::smooth})
        EXPECT_EQ(parseSurfaceNormals(toString(m)), m);
    EXPECT_THROW(parseSurfaceNormals("bicubic"), InputError);
    EXPECT_THROW(parseSurfaceNormals(""), InputError);
}

TEST(PhotonTracer, FootprintWallGrid) {
    Surface s = makeSlab(200, 100, 0.02, 1.0, Eigen::Vector2d(1.0, -2.0));
    const WallGrid exact = footprintWallGrid(s, 0.1);
    EXPECT_EQ(exact.nx, 40);
    EXPECT_EQ(exact.ny, 20);
    EXPECT_NEAR(exact.origin_mm.x(), 1.0, 1e-12);
    EXPECT_NEAR(exact.origin_mm.y(), -2.0, 1e-12);
    const WallGrid covering = footprintWallGrid(s, 0.3);  // 4 x 2 mm in 0.3 mm pixels
    EXPECT_EQ(covering.nx, 14);
    EXPECT_EQ(covering.ny, 7);
    EXPECT_NEAR(covering.origin_mm.x() + 0.5 * covering.widthMm(), 3.0, 1e-12);
    EXPECT_NEAR(covering.origin_mm.y() + 0.5 * covering.heightMm(), -1.0, 1e-12);
    EXPECT_THROW(footprintWallGrid(s, 0.0), InputError);
}

// --- Bad input ----------------------------------------------------------------

TEST(PhotonTracer, BadInputThrowsInputError) {
    const Surface good = plane(16, 16, 0.1, 1.0, 0.0);
    TraceOptions o;
    o.photons = 100;
    EXPECT_NO_THROW(tracePhotons(good, o));
    auto throws = [&](const Surface& s, const TraceOptions& opt) { EXPECT_THROW(tracePhotons(s, opt), InputError); };
    Surface s = good;
    s.at(3, 4) = std::numeric_limits<float>::quiet_NaN();
    throws(s, o);
    s.at(3, 4) = std::numeric_limits<float>::infinity();
    throws(s, o);
    s.at(3, 4) = -0.1f;
    throws(s, o);
    s = good;
    s.distance_mm = 0.0;
    throws(s, o);
    s.distance_mm = -5.0;
    throws(s, o);
    s = good;
    s.distance_mm = 0.5;  // the wall inside the lens
    throws(s, o);
    s.reflective = true;  // a mirror's wall is on the other side: fine
    EXPECT_NO_THROW(tracePhotons(s, o));

    TraceOptions bad = o;
    bad.photons = 0;
    throws(good, bad);
    bad = o;
    bad.distance_mm = std::numeric_limits<double>::infinity();
    throws(good, bad);
    bad = o;
    bad.point_light = true;
    bad.light_mm = Eigen::Vector3d(0.8, 0.8, 0.0);
    throws(good, bad);
    bad.light_mm.z() = -10.0;
    throws(good, bad);
    bad.light_mm.z() = std::numeric_limits<double>::quiet_NaN();
    throws(good, bad);
    bad = o;
    bad.wall.pixel_mm = 0.0;
    throws(good, bad);
    bad.wall.pixel_mm = -1.0;
    throws(good, bad);
    bad = o;
    bad.wall = WallGrid{Eigen::Vector2d(0, 0), 0.1, 10, 0};
    throws(good, bad);
    bad = o;
    bad.normals = static_cast<SurfaceNormals>(7);
    throws(good, bad);

    // The message is one line and names the value.
    bad = o;
    bad.point_light = true;
    bad.light_mm = Eigen::Vector3d(0.8, 0.8, -3.0);
    try {
        tracePhotons(good, bad);
        FAIL();
    } catch (const InputError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("-3"), std::string::npos) << what;
        EXPECT_EQ(what.find('\n'), std::string::npos);
    }
}

}  // namespace
}  // namespace caustic
