#include "caustic/core/lens/surface.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/io/json_file.h"
#include "caustic/core/io/pfm.h"
#include "caustic/core/util/error.h"

namespace caustic {

Surface makeSlab(int nx, int ny, double pixel_mm, double t_mm, Eigen::Vector2d origin_mm) {
    Surface s;
    s.nx = nx;
    s.ny = ny;
    s.pixel_mm = pixel_mm;
    s.origin_mm = origin_mm;
    s.thickness_mm.assign(static_cast<std::size_t>(nx) * ny, static_cast<float>(t_mm));
    s.base_thickness_mm = t_mm;
    return s;
}

SurfaceSample sampleSurface(const Surface& s, double x, double y) {
    // Continuous sample coordinates: sample (i, j) at (i, j). The half-pixel
    // strip beyond the outermost centres continues the edge cell's bilinear
    // patch (linear extrapolation): a flat extension would point that strip's
    // light straight down, away from where the surface aims it.
    const double u = (x - s.origin_mm.x()) / s.pixel_mm - 0.5, v = (y - s.origin_mm.y()) / s.pixel_mm - 0.5;
    const int i = std::clamp(static_cast<int>(std::floor(u)), 0, std::max(s.nx - 2, 0));
    const int j = std::clamp(static_cast<int>(std::floor(v)), 0, std::max(s.ny - 2, 0));
    const int i1 = std::min(i + 1, s.nx - 1), j1 = std::min(j + 1, s.ny - 1);
    const double fu = i1 != i ? u - i : 0.0, fv = j1 != j ? v - j : 0.0;
    const double t00 = s.at(i, j), t10 = s.at(i1, j), t01 = s.at(i, j1), t11 = s.at(i1, j1);
    SurfaceSample out;
    out.t_mm = (1 - fv) * ((1 - fu) * t00 + fu * t10) + fv * ((1 - fu) * t01 + fu * t11);
    out.gradient = Eigen::Vector2d(((1 - fv) * (t10 - t00) + fv * (t11 - t01)) / s.pixel_mm,
                                   ((1 - fu) * (t01 - t00) + fu * (t11 - t10)) / s.pixel_mm);
    return out;
}

void checkSurface(const Surface& s, const std::string& what) {
    if (s.nx <= 0 || s.ny <= 0) throw InputError(what + ": surface has no samples");
    if (s.thickness_mm.size() != static_cast<std::size_t>(s.nx) * s.ny)
        throw InputError(what + ": surface data holds " + std::to_string(s.thickness_mm.size()) + " samples, not " +
                         std::to_string(s.nx) + " x " + std::to_string(s.ny));
    if (!(s.pixel_mm > 0.0) || !std::isfinite(s.pixel_mm))
        throw InputError(what + ": pixel_mm must be positive, got " + std::to_string(s.pixel_mm));
    if (!(s.ior > 1.0) || !std::isfinite(s.ior))
        throw InputError(what + ": index of refraction must be greater than 1, got " + std::to_string(s.ior));
    if (!(s.distance_mm > 0.0) || !std::isfinite(s.distance_mm))
        throw InputError(what + ": distance_mm must be positive, got " + std::to_string(s.distance_mm));
    if (!(s.base_thickness_mm >= 0.0) || !std::isfinite(s.base_thickness_mm))
        throw InputError(what + ": base_thickness_mm must be >= 0, got " + std::to_string(s.base_thickness_mm));
    if (!(s.origin_mm.array().abs() <= kMaxSurfaceOriginMm).all())
        throw InputError(what + ": origin_mm must lie within " + std::to_string(int(kMaxSurfaceOriginMm)) +
                         " mm of the axis, got (" + std::to_string(s.origin_mm.x()) + ", " +
                         std::to_string(s.origin_mm.y()) + ")");
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) {
            const float t = s.at(i, j);
            if (!std::isfinite(t))
                throw InputError(what + ": thickness is not finite at sample (" + std::to_string(i) + ", " +
                                 std::to_string(j) + ")");
            if (t < 0.0f) {
                std::ostringstream msg;
                msg << what << ": negative thickness " << t << " mm at sample (" << i << ", " << j << ")";
                throw InputError(msg.str());
            }
        }
}

std::filesystem::path sidecarPath(const std::filesystem::path& pfm) {
    std::filesystem::path p = pfm;
    return p.replace_extension(".json");
}

std::filesystem::path previewPath(const std::filesystem::path& pfm) {
    std::filesystem::path p = pfm;
    return p.replace_extension(".png");
}

void writeSurface(const std::filesystem::path& pfm, const Surface& s) {
    checkSurface(s, pfm.string());
    if (pfm.extension() != ".pfm") throw InputError(pfm.string() + ": a surface is written as .pfm");
    nlohmann::json side = {{"width_mm", s.widthMm()},
                           {"height_mm", s.heightMm()},
                           {"pixel_mm", s.pixel_mm},
                           {"frame", "optics"},
                           {"base_thickness_mm", s.base_thickness_mm},
                           {"ior", s.ior},
                           {"distance_mm", s.distance_mm},
                           {"origin_mm", {s.origin_mm.x(), s.origin_mm.y()}},
                           {"reflective", s.reflective}};
    // Preview: thin black, thick white, top row first as pictures are.
    const auto [lo, hi] = std::minmax_element(s.thickness_mm.begin(), s.thickness_mm.end());
    const double range = std::max(double(*hi) - double(*lo), 1e-12);
    Image preview(s.nx, s.ny);
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) preview.at(i, s.ny - 1 - j) = static_cast<float>((s.at(i, j) - *lo) / range);
    const std::string png = encodePngGrey16(preview);
    writeFileAtomically(sidecarPath(pfm), side.dump(2) + "\n");
    writePfm(pfm, FloatMap{s.nx, s.ny, s.thickness_mm});
    writeFileAtomically(previewPath(pfm), png);
}

Surface readSurface(const std::filesystem::path& pfm) {
    const std::string name = pfm.string();
    const std::filesystem::path side_path = sidecarPath(pfm);
    std::error_code ec;
    if (!std::filesystem::exists(std::filesystem::symlink_status(side_path, ec)))
        throw InputError(side_path.string() + ": no such file (the surface's sidecar, beside " + name + ")");
    const nlohmann::json side = readJsonObjectFile(side_path, "a surface sidecar");
    auto number = [&](const char* key) {
        if (!side.contains(key) || !side.at(key).is_number())
            throw InputError(side_path.string() + ": missing or non-numeric \"" + key + "\"");
        return side.at(key).get<double>();
    };
    if (!side.contains("frame") || side.at("frame") != "optics")
        throw InputError(side_path.string() + ": \"frame\" must be \"optics\"");
    FloatMap map = readPfm(pfm);
    Surface s;
    s.nx = map.width;
    s.ny = map.height;
    s.pixel_mm = number("pixel_mm");
    s.base_thickness_mm = number("base_thickness_mm");
    s.ior = number("ior");
    s.distance_mm = number("distance_mm");
    if (side.contains("origin_mm")) {
        const auto& o = side.at("origin_mm");
        if (!o.is_array() || o.size() != 2 || !o[0].is_number() || !o[1].is_number())
            throw InputError(side_path.string() + ": \"origin_mm\" must be [x, y]");
        s.origin_mm = Eigen::Vector2d(o[0].get<double>(), o[1].get<double>());
    }
    if (side.contains("reflective")) {
        if (!side.at("reflective").is_boolean())
            throw InputError(side_path.string() + ": \"reflective\" must be true or false");
        s.reflective = side.at("reflective").get<bool>();
    }
    const double w = number("width_mm"), h = number("height_mm");
    auto agrees = [&](double mm, int count) { return std::abs(mm - count * s.pixel_mm) <= 1e-6 * std::max(1.0, mm); };
    if (!(s.pixel_mm > 0.0) || !agrees(w, s.nx) || !agrees(h, s.ny)) {
        std::ostringstream msg;
        msg << side_path.string() << ": sidecar says " << w << " x " << h << " mm at " << s.pixel_mm
            << " mm pixels, but " << name << " has " << s.nx << " x " << s.ny << " samples";
        throw InputError(msg.str());
    }
    s.thickness_mm = std::move(map.values);
    checkSurface(s, name);
    return s;
}

}  // namespace caustic
