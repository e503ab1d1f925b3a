// The lens's option names and checks, apart from the assembly itself so that
// what reads a job file links without the solver.
#include <cmath>
#include <cstdint>
#include <string>

#include "caustic/core/lens/lens_assembly.h"
#include "caustic/core/lens/micropatch.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"

namespace caustic {

int facetsPerPatch(const AssemblyOptions& o) {
    const double ratio = o.patch_mm / o.pixel_mm;
    const int n = static_cast<int>(std::lround(ratio));
    if (n < 2 || std::abs(ratio - n) > 1e-6 * ratio)
        throw InputError("the surface pixel (" + general(o.pixel_mm) + " mm) must divide the patch (" +
                         general(o.patch_mm) + " mm) into at least 2 samples");
    return n;
}

const char* toString(AssemblyMode mode) { return mode == AssemblyMode::global ? "global" : "patches"; }

AssemblyMode parseAssemblyMode(const std::string& name) {
    if (name == "patches") return AssemblyMode::patches;
    if (name == "global") return AssemblyMode::global;
    throw InputError("assembly mode must be \"patches\" or \"global\", got \"" + name + "\"");
}

void validate(const AssemblyOptions& o) {
    if (!(o.patch_mm > 0.0) || !std::isfinite(o.patch_mm))
        throw InputError("patch size must be > 0 mm, got " + general(o.patch_mm));
    if (!(o.pixel_mm > 0.0) || !std::isfinite(o.pixel_mm))
        throw InputError("surface pixel must be > 0 mm, got " + general(o.pixel_mm));
    facetsPerPatch(o);
    if (!(o.base_thickness_mm >= 0.0) || !std::isfinite(o.base_thickness_mm))
        throw InputError("base thickness must be >= 0 mm, got " + general(o.base_thickness_mm));
    if (!(o.optics.distance_mm > 0.0) || !std::isfinite(o.optics.distance_mm))
        throw InputError("distance to the wall must be > 0 mm, got " + general(o.optics.distance_mm));
    if (!o.optics.reflective && !(o.optics.ior > 1.0))
        throw InputError("index of refraction of a lens must be > 1, got " + general(o.optics.ior));
    if (o.height_rounds < 0) throw InputError("height rounds must be >= 0, got " + std::to_string(o.height_rounds));
    if (o.rows < 0 || o.cols < 0 || (o.rows == 0) != (o.cols == 0))
        throw InputError("give both rows and cols of the patch grid, or neither");
    if (o.optics.light.point && !(o.optics.light.position_mm.allFinite() && o.optics.light.position_mm.z() > 0.0))
        throw InputError("a point light must lie above the lens (z > 0)");
}

void validateSurfaceSize(const AssemblyOptions& o, std::int64_t kernels) {
    const double n = std::round(o.patch_mm / o.pixel_mm);
    const double samples = static_cast<double>(kernels) * n * n;
    if (!(samples <= static_cast<double>(kMaxSurfaceSamples)))
        throw InputError("the surface would have " + general(samples) + " samples (" + std::to_string(kernels) +
                         " patches of " + general(n) + " x " + general(n) + " at " + general(o.pixel_mm) +
                         " mm pixels), more than the " + std::to_string(kMaxSurfaceSamples) +
                         " allowed; use a coarser surface pixel");
}

const char* toString(PatchMap map) { return map == PatchMap::separable ? "separable" : "concentric"; }

PatchMap parsePatchMap(const std::string& name) {
    if (name == "concentric") return PatchMap::concentric;
    if (name == "separable") return PatchMap::separable;
    throw InputError("patch map must be \"concentric\" or \"separable\", got \"" + name + "\"");
}

}  // namespace caustic
