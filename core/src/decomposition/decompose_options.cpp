// The decomposition's checks, apart from the EM so that what reads a job file
// links without it.
#include <cmath>
#include <string>

#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"

namespace caustic {

void validate(const DecomposeOptions& o) {
    auto fail = [](const std::string& what) { throw InputError(what); };
    if (o.gaussians < 1) fail("number of Gaussians must be at least 1, got " + std::to_string(o.gaussians));
    if (o.gaussians > 1'000'000)
        fail("number of Gaussians must be at most 1000000, got " + std::to_string(o.gaussians));
    if (o.samples < 1) fail("number of samples must be at least 1, got " + std::to_string(o.samples));
    if (o.samples > 1'000'000'000) fail("number of samples must be at most 1e9, got " + std::to_string(o.samples));
    if (o.gaussians > o.samples)
        fail("more Gaussians (" + std::to_string(o.gaussians) + ") than samples (" + std::to_string(o.samples) +
             "): each kernel needs samples to fit");
    if (o.iterations < 0) fail("number of iterations must be at least 0, got " + std::to_string(o.iterations));
    if (!(o.width_mm >= kMinTargetWidthMm) || !(o.width_mm <= kMaxTargetWidthMm))
        fail("target width must be a positive number of mm, between 0.01 and 10000, got " + general(o.width_mm));
    if (!(o.cutoff > 0.0) || o.cutoff > 12.0)
        fail("EM cut-off must be in (0, 12] standard deviations, got " + std::to_string(o.cutoff));
    if (!(o.eigenvalue_floor_px2 > 0.0) || !std::isfinite(o.eigenvalue_floor_px2))
        fail("eigenvalue floor must be positive, got " + std::to_string(o.eigenvalue_floor_px2));
    if (o.ccvt_points_per_site < 1) fail("CCVT points per site must be at least 1");
    if (o.ccvt_max_points < o.gaussians) fail("CCVT point budget must be at least one point per Gaussian");
    if (o.ccvt_max_iterations < 1) fail("CCVT iterations must be at least 1");
    if (o.ccvt_neighbours < 1) fail("CCVT neighbours must be at least 1");
}

}  // namespace caustic
