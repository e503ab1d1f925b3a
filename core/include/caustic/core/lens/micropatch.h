#pragma once
// A micropatch: the square of lens that throws one Gaussian kernel
// (docs/optics.md §4; the paper's section 5).

#include <Eigen/Core>
#include <string>

#include "caustic/core/decomposition/gaussian_mixture.h"
#include "caustic/core/lens/gradient_integration.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/simulation/photon_tracer.h"

namespace caustic {

struct PatchLight {
    bool point = false;                                     // false: collimated, from +z travelling -z
    Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // a point light, optics frame, z > 0
};

// How the patch's square of facets is spread over the kernel.
enum class PatchMap {
    // The paper's: Shirley and Chiu's concentric map onto a disc, then the
    // radial Gaussian (a disc truncated at k sigma). Its kinks along the
    // square's diagonals survive the integration as folds in the caustic.
    concentric,
    // Each axis through the quantile of a 1-D normal truncated at k sigma, then
    // the symmetric square root of the covariance: smooth everywhere, a
    // Gaussian truncated to a square (more of its light kept at the same k).
    separable,
};
const char* toString(PatchMap map);
PatchMap parsePatchMap(const std::string& name);  // throws InputError

struct MicropatchOptions {
    double size_mm = 2.8;            // a: side of the square patch
    int facets = 140;                // facets along a side (pitch a / N = 0.02 mm by default)
    double distance_mm = 250.0;      // D: wall at z = -D (z = +D for a mirror)
    double ior = 1.49;               // glass (configs/materials/pmma.toml)
    bool reflective = false;         // a first-surface mirror instead of a lens
    double truncation_sigmas = 3.0;  // k: the Gaussian is cut at k sigma (98.9 % of its light at 3)
    PatchMap map = PatchMap::concentric;
    double base_thickness_mm = 3.0;  // the patch's thinnest glass
    PatchLight light;                // collimated by default
    int refinements = 2;             // re-aim every facet from its integrated height this many times
    // The least-squares surface cannot follow the paper's mapping exactly (the
    // concentric map shears; a rotated anisotropic scaling is not curl-free),
    // so its caustic comes out 2-4 % narrower than designed. Each correction
    // traces the patch and shifts the designed mean and covariance by what the
    // caustic missed; 0 gives the paper's open-loop design. One correction
    // leaves under 0.2 % (bench/RESULTS.md).
    int moment_corrections = 1;
    std::int64_t correction_photons = 100'000;  // photons per correction trace (stratified jitter: low noise)
};

struct Micropatch {
    Surface surface;               // the patch alone: N x N samples, one per facet
    double residual_rms = 0.0;     // slope mismatch left by the integration (dimensionless)
    double height_range_mm = 0.0;  // max T - min T
    Gaussian designed;             // the kernel the final surface was designed for (after corrections)
};

// Designs the patch centred at `centre_mm` (on the lens) that throws `kernel`
// (mean and covariance on the wall, optics frame). Throws InputError for a
// covariance that is not positive definite, a distance, size or facet count
// out of range, a point light below the lens, or a kernel the light cannot
// reach (total internal reflection). `integrator` may be shared between
// patches with the same facet count; null builds one.
Micropatch designMicropatch(const Gaussian& kernel, const Eigen::Vector2d& centre_mm, const MicropatchOptions& options,
                            const GradientIntegrator* integrator = nullptr);

// Traces a designed patch alone, lit as `options` says (a point light also
// through the flat face around it, as inside a larger lens), for its caustic's
// mean and covariance. The moment corrections use it.
TraceResult traceMicropatch(const Micropatch& patch, const MicropatchOptions& options, std::int64_t photons,
                            std::uint64_t seed = 1);

// The pieces, for tests and for the assembly.

// Shirley and Chiu's concentric map from the unit square to the unit disc.
Eigen::Vector2d concentricDisk(double s, double t);

// The wall point of patch parameters (s, t) for a kernel, truncated at k sigma:
// p = -sqrt(Sigma / c(k)) q + mu.
Eigen::Vector2d wallPoint(double s, double t, const Eigen::Vector2d& mean, const Eigen::Matrix2d& sqrt_cov_design,
                          double k);

// c(k): the covariance of a 2-D Gaussian truncated at k sigma, relative to the untruncated.
double truncatedCovarianceFactor(double k);

// The separable map's wall point: p = mu - sqrt(Sigma / c1(k)) (f(s), f(t)),
// f the quantile of a unit normal truncated to [-k, k].
Eigen::Vector2d separableWallPoint(double s, double t, const Eigen::Vector2d& mean,
                                   const Eigen::Matrix2d& sqrt_cov_design, double k);

// f(u): the quantile at u in (0, 1) of a unit normal truncated to [-k, k].
double truncatedNormalQuantile(double u, double k);

// c1(k): the variance of a unit normal truncated to [-k, k].
double truncatedVarianceFactor1d(double k);

// The symmetric square root of a symmetric positive definite 2 x 2 matrix.
Eigen::Matrix2d sqrtSymmetric(const Eigen::Matrix2d& m);

// The milled-face gradient (dT/dx, dT/dy) that sends light arriving inside the
// glass along unit `incident` to leave along unit `outgoing` (refraction, vector
// Snell: normal into the glass parallel to outgoing - ior * incident), or, for
// a mirror, reflects it (normal parallel to outgoing - incident). Returns false
// when no surface can do it (the normal would face away).
bool facetGradient(const Eigen::Vector3d& incident, const Eigen::Vector3d& outgoing, double ior, bool reflective,
                   Eigen::Vector2d& gradient);

// Where a ray from a point light must cross the flat face z = 0 to reach `g`
// (below the face, in glass of index `ior`) after refracting there.
Eigen::Vector3d flatFaceEntry(const Eigen::Vector3d& light_mm, const Eigen::Vector3d& g_mm, double ior);

}  // namespace caustic
