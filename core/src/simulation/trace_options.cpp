// The tracer's option names, apart from the tracer so that what reads a job
// file links without it.
#include <cmath>
#include <numbers>
#include <string>

#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"

namespace caustic {

const char* toString(SurfaceNormals normals) {
    switch (normals) {
        case SurfaceNormals::bilinear:
            return "bilinear";
        case SurfaceNormals::smooth:
            return "smooth";
    }
    return "?";
}

SurfaceNormals parseSurfaceNormals(const std::string& name) {
    if (name == "bilinear") return SurfaceNormals::bilinear;
    if (name == "smooth") return SurfaceNormals::smooth;
    throw InputError("surface normals must be bilinear or smooth, got '" + name + "'");
}

double sourceAngularDiameterDeg(double size_mm, double distance_mm) {
    if (!(size_mm >= 0.0) || !std::isfinite(size_mm) || !(distance_mm > 0.0) || !std::isfinite(distance_mm))
        throw InputError("light source needs a size >= 0 and a distance > 0 in mm, got " + general(size_mm) + " and " +
                         general(distance_mm));
    return 2.0 * std::atan(0.5 * size_mm / distance_mm) * 180.0 / std::numbers::pi;
}

}  // namespace caustic
