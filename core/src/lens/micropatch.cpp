#include "caustic/core/lens/micropatch.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>

#include "caustic/core/util/error.h"

namespace caustic {

Eigen::Vector2d concentricDisk(double s, double t) {
    const double a = 2.0 * s - 1.0, b = 2.0 * t - 1.0;
    if (a == 0.0 && b == 0.0) return Eigen::Vector2d::Zero();
    double r, phi;
    if (a * a > b * b) {
        r = a;
        phi = (std::numbers::pi / 4.0) * (b / a);
    } else {
        r = b;
        phi = std::numbers::pi / 2.0 - (std::numbers::pi / 4.0) * (a / b);
    }
    return {r * std::cos(phi), r * std::sin(phi)};
}

double truncatedCovarianceFactor(double k) {
    const double e = std::exp(-0.5 * k * k);
    return (1.0 - (1.0 + 0.5 * k * k) * e) / (1.0 - e);
}

namespace {
double normalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }
}  // namespace

double truncatedVarianceFactor1d(double k) {
    const double pdf = std::exp(-0.5 * k * k) / std::sqrt(2.0 * std::numbers::pi);
    return 1.0 - 2.0 * k * pdf / (2.0 * normalCdf(k) - 1.0);
}

double truncatedNormalQuantile(double u, double k) {
    const double lo_p = normalCdf(-k), hi_p = normalCdf(k);
    const double target = lo_p + u * (hi_p - lo_p);
    // Bisection to a bracket of 1e-12, then Newton: the CDF is smooth and its
    // density is at least phi(k) on [-k, k].
    double lo = -k, hi = k;
    for (int i = 0; i < 64 && hi - lo > 1e-12; ++i) {
        const double mid = 0.5 * (lo + hi);
        (normalCdf(mid) < target ? lo : hi) = mid;
    }
    double x = 0.5 * (lo + hi);
    for (int i = 0; i < 2; ++i)
        x -= (normalCdf(x) - target) / (std::exp(-0.5 * x * x) / std::sqrt(2.0 * std::numbers::pi));
    return x;
}

Eigen::Vector2d separableWallPoint(double s, double t, const Eigen::Vector2d& mean, const Eigen::Matrix2d& sqrt_cov,
                                   double k) {
    return mean - sqrt_cov * Eigen::Vector2d(truncatedNormalQuantile(s, k), truncatedNormalQuantile(t, k));
}

Eigen::Vector2d wallPoint(double s, double t, const Eigen::Vector2d& mean, const Eigen::Matrix2d& sqrt_cov, double k) {
    // The disc scaled by rho maps to the Gaussian truncated at k sigma.
    const double rho = std::sqrt(1.0 - std::exp(-0.5 * k * k));
    const Eigen::Vector2d d = rho * concentricDisk(s, t);
    const double r2 = d.squaredNorm();
    // R = sqrt(-2 ln(1 - r^2) / r^2), sqrt(2) at r = 0; log1p keeps it exact near 0.
    const double radius = r2 > 0.0 ? std::sqrt(-2.0 * std::log1p(-r2) / r2) : std::sqrt(2.0);
    return mean - sqrt_cov * (radius * d);
}

Eigen::Matrix2d sqrtSymmetric(const Eigen::Matrix2d& m) {
    const SymmetricEigen2 e = eigenSymmetric2(m);
    const double lo = std::sqrt(std::max(e.lambda_min, 0.0)), hi = std::sqrt(std::max(e.lambda_max, 0.0));
    return lo * Eigen::Matrix2d::Identity() + (hi - lo) * (e.major * e.major.transpose());
}

bool facetGradient(const Eigen::Vector3d& incident, const Eigen::Vector3d& outgoing, double ior, bool reflective,
                   Eigen::Vector2d& gradient) {
    Eigen::Vector3d n;
    if (reflective) {
        n = outgoing - incident;
    } else {
        // Past the largest deviation a glass-air face can give (the light would
        // leave on the glass side of the face), no surface refracts i into o.
        if (!(ior * incident.dot(outgoing) > 1.0)) return false;
        n = outgoing - ior * incident;
    }
    if (!(n.z() > 1e-12 * n.norm())) return false;
    gradient = Eigen::Vector2d(n.x() / n.z(), n.y() / n.z());
    return true;
}

Eigen::Vector3d flatFaceEntry(const Eigen::Vector3d& light, const Eigen::Vector3d& g, double ior) {
    // In the vertical plane through the light and g: the crossing at horizontal
    // distance a from the light's foot satisfies sin(air) = ior sin(glass):
    // F(a) = a / |(a, h_air)| - ior (d - a) / |(d - a, h_glass)|, increasing in a,
    // solved by Newton's method inside a shrinking bracket.
    const Eigen::Vector2d foot = light.head<2>(), target = g.head<2>();
    const double d = (target - foot).norm();
    const double h_air = light.z(), h_glass = -g.z();
    if (d <= 1e-15 * (h_air + h_glass)) return {foot.x(), foot.y(), 0.0};
    const double ha2 = h_air * h_air, hg2 = h_glass * h_glass;
    double lo = 0.0, hi = d;
    double a = d * h_air / (h_air + h_glass);  // the unrefracted straight line
    for (int iter = 0; iter < 60; ++iter) {
        const double ra = std::sqrt(a * a + ha2), rg = std::sqrt((d - a) * (d - a) + hg2);
        const double v = a / ra - ior * (d - a) / rg;
        if (v > 0.0)
            hi = a;
        else
            lo = a;
        const double step = v / (ha2 / (ra * ra * ra) + ior * hg2 / (rg * rg * rg));
        // Newton converges quadratically; a few ulps of d is as close as rounding allows.
        if (std::abs(step) <= 4e-16 * d || hi - lo <= 4e-16 * d) {
            a -= step;
            break;
        }
        a -= step;
        if (!(a > lo && a < hi)) a = 0.5 * (lo + hi);  // Newton left the bracket: bisect
    }
    const Eigen::Vector2d p = foot + (target - foot) * (a / d);
    return {p.x(), p.y(), 0.0};
}

namespace {

void validate(const Gaussian& kernel, const MicropatchOptions& o) {
    auto number = [](double v) {
        std::ostringstream s;
        s << v;
        return s.str();
    };
    checkCovariance(kernel.cov_mm2, "kernel");
    if (!kernel.mean_mm.allFinite()) throw InputError("kernel mean is not finite");
    if (!(o.size_mm > 0.0) || !std::isfinite(o.size_mm))
        throw InputError("patch size must be positive, got " + number(o.size_mm) + " mm");
    if (!(o.distance_mm > 0.0) || !std::isfinite(o.distance_mm))
        throw InputError("throw distance must be positive, got " + number(o.distance_mm) + " mm");
    if (o.facets < 2 || o.facets > 4096)
        throw InputError("facets per side must be in [2, 4096], got " + std::to_string(o.facets));
    if (!(o.ior > 1.0) || !std::isfinite(o.ior))
        throw InputError("index of refraction must exceed 1, got " + number(o.ior));
    if (!(o.truncation_sigmas > 0.5) || o.truncation_sigmas > 8.0)
        throw InputError("truncation must be in (0.5, 8] sigma, got " + number(o.truncation_sigmas));
    if (!(o.base_thickness_mm >= 0.0) || !std::isfinite(o.base_thickness_mm))
        throw InputError("base thickness must be >= 0, got " + number(o.base_thickness_mm) + " mm");
    if (o.light.point && (!o.light.position_mm.allFinite() || !(o.light.position_mm.z() > 0.0)))
        throw InputError("a point light must be above the lens (z > 0), got z = " + number(o.light.position_mm.z()) +
                         " mm");
    if (o.refinements < 0 || o.refinements > 10) throw InputError("refinements must be in [0, 10]");
    if (o.moment_corrections < 0 || o.moment_corrections > 10)
        throw InputError("moment corrections must be in [0, 10]");
    if (o.moment_corrections > 0 && o.correction_photons < 1000)
        throw InputError("correction photons must be at least 1000, got " + std::to_string(o.correction_photons));
}

}  // namespace

namespace {

// The open-loop design of docs/optics.md §4 for `kernel`.
Micropatch designOnce(const Gaussian& kernel, const Eigen::Vector2d& centre, const MicropatchOptions& o,
                      const GradientIntegrator* integrator) {
    const int n = o.facets, count = n * n;
    const double pitch = o.size_mm / n;
    const Eigen::Vector2d origin = centre - Eigen::Vector2d::Constant(0.5 * o.size_mm);
    const double k = o.truncation_sigmas;
    // Designed for Sigma / c(k): truncation shrinks the covariance by c(k).
    const bool separable = o.map == PatchMap::separable;
    const Eigen::Matrix2d root =
        sqrtSymmetric(kernel.cov_mm2 / (separable ? truncatedVarianceFactor1d(k) : truncatedCovarianceFactor(k)));
    const double wall_z = o.reflective ? o.distance_mm : -o.distance_mm;

    std::vector<double> quantile(separable ? n : 0);
    for (int i = 0; i < static_cast<int>(quantile.size()); ++i) quantile[i] = truncatedNormalQuantile((i + 0.5) / n, k);
    std::vector<Eigen::Vector3d> wall(count);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d p =
                separable ? Eigen::Vector2d(kernel.mean_mm - root * Eigen::Vector2d(quantile[i], quantile[j]))
                          : wallPoint((i + 0.5) / n, (j + 0.5) / n, kernel.mean_mm, root, k);
            wall[j * n + i] = Eigen::Vector3d(p.x(), p.y(), wall_z);
        }

    std::vector<double> t(count, o.base_thickness_mm), gx(count), gy(count), h;
    double residual = 0.0;
    for (int round = 0; round <= o.refinements; ++round) {
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const int f = j * n + i;
                const Eigen::Vector3d g(origin.x() + (i + 0.5) * pitch, origin.y() + (j + 0.5) * pitch, -t[f]);
                Eigen::Vector3d incident(0.0, 0.0, -1.0);
                if (o.light.point)
                    incident =
                        (o.reflective ? g - o.light.position_mm : g - flatFaceEntry(o.light.position_mm, g, o.ior))
                            .normalized();
                const Eigen::Vector3d outgoing = (wall[f] - g).normalized();
                Eigen::Vector2d grad;
                if (!facetGradient(incident, outgoing, o.ior, o.reflective, grad)) {
                    std::ostringstream msg;
                    msg << "the kernel at (" << kernel.mean_mm.x() << ", " << kernel.mean_mm.y()
                        << ") mm cannot be reached from the patch at (" << centre.x() << ", " << centre.y()
                        << ") mm: the deviation exceeds what " << (o.reflective ? "a mirror" : "the glass")
                        << " can give";
                    throw InputError(msg.str());
                }
                gx[f] = grad.x();
                gy[f] = grad.y();
            }
        residual = integrator->integrate(gx, gy, pitch, h);
        const double lowest = *std::min_element(h.begin(), h.end());
        for (int f = 0; f < count; ++f) t[f] = o.base_thickness_mm + (h[f] - lowest);
    }

    Micropatch out;
    Surface& s = out.surface;
    s.nx = s.ny = n;
    s.pixel_mm = pitch;
    s.origin_mm = origin;
    s.thickness_mm.assign(t.begin(), t.end());
    s.base_thickness_mm = o.base_thickness_mm;
    s.ior = o.ior;
    s.distance_mm = o.distance_mm;
    s.reflective = o.reflective;
    out.residual_rms = residual;
    const auto [lo, hi] = std::minmax_element(t.begin(), t.end());
    out.height_range_mm = *hi - *lo;
    out.designed = kernel;
    return out;
}

}  // namespace

TraceResult traceMicropatch(const Micropatch& patch, const MicropatchOptions& o, std::int64_t photons,
                            std::uint64_t seed) {
    TraceOptions t;
    t.photons = photons;
    t.seed = seed;
    t.point_light = o.light.point;
    t.light_mm = o.light.position_mm;
    t.wall.pixel_mm = std::max(o.size_mm, 1e-9);  // only the moments are used
    t.wall.nx = t.wall.ny = 1;
    if (o.light.point) {
        // A lone patch inside a larger block: its milled face is lit through
        // the flat face beyond its own footprint, up to the lateral run of the
        // steepest ray through the thickest glass (air's angle bounds glass's).
        const double thickest = *std::max_element(patch.surface.thickness_mm.begin(), patch.surface.thickness_mm.end());
        const Eigen::Vector2d centre = patch.surface.origin_mm + Eigen::Vector2d::Constant(0.5 * o.size_mm);
        const double reach = (o.light.position_mm.head<2>() - centre).norm() + o.size_mm;
        t.emission_margin_mm = 1.5 * thickest * reach / o.light.position_mm.z() + 2.0 * patch.surface.pixel_mm;
    }
    return tracePhotons(patch.surface, t);
}

Micropatch designMicropatch(const Gaussian& kernel, const Eigen::Vector2d& centre, const MicropatchOptions& o,
                            const GradientIntegrator* integrator) {
    validate(kernel, o);
    std::unique_ptr<GradientIntegrator> own;
    if (!integrator || integrator->nx() != o.facets || integrator->ny() != o.facets) {
        own = std::make_unique<GradientIntegrator>(o.facets, o.facets);
        integrator = own.get();
    }
    Gaussian design = kernel;
    Micropatch patch = designOnce(design, centre, o, integrator);
    for (int round = 0; round < o.moment_corrections; ++round) {
        const TraceResult r = traceMicropatch(patch, o, o.correction_photons, 0x5eed);
        // Shift the design by what the caustic missed; stop if that would leave
        // the covariance indefinite (a kernel far too small to design).
        Gaussian next = design;
        next.mean_mm += kernel.mean_mm - r.mean_mm;
        next.cov_mm2 += kernel.cov_mm2 - r.cov_mm2;
        next.cov_mm2 = 0.5 * (next.cov_mm2 + next.cov_mm2.transpose()).eval();
        if (!(eigenSymmetric2(next.cov_mm2).lambda_min > 0.0)) break;
        design = next;
        patch = designOnce(design, centre, o, integrator);
    }
    return patch;
}

}  // namespace caustic
