// The tracer's option names, apart from the tracer so that what reads a job
// file links without it.
#include <string>

#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/error.h"

namespace caustic {

const char* toString(SurfaceNormals normals) {
    switch (normals) {
        case SurfaceNormals::bilinear: return "bilinear";
        case SurfaceNormals::smooth: return "smooth";
    }
    return "?";
}

SurfaceNormals parseSurfaceNormals(const std::string& name) {
    if (name == "bilinear") return SurfaceNormals::bilinear;
    if (name == "smooth") return SurfaceNormals::smooth;
    throw InputError("surface normals must be bilinear or smooth, got '" + name + "'");
}

}  // namespace caustic
