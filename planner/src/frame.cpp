#include "caustic/planner/frame.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "caustic/core/util/error.h"

namespace caustic::planner {

PartPlacement placePart(const Surface& s, const Stock& stock) {
    return placePart(s, stock,
                     Eigen::Vector2d(0.5 * (stock.size_x_mm - s.widthMm()), 0.5 * (stock.size_y_mm - s.heightMm())));
}

PartPlacement placePart(const Surface& s, const Stock& stock, Eigen::Vector2d offset_mm) {
    PartPlacement p;
    p.optics_origin_mm = s.origin_mm;
    p.width_mm = s.widthMm();
    p.height_mm = s.heightMm();
    // Snap the corner to the machine's 0.01 mm steps' grid so sample centres
    // land on representable positions; a pixel is a multiple of it in practice.
    p.machine_x0_mm = std::round(offset_mm.x() * 100.0) / 100.0;
    p.machine_y0_mm = std::round(offset_mm.y() * 100.0) / 100.0;
    p.floor_z_mm = -stock.thickness_mm;
    return p;
}

Point3 machineFromOptics(const PartPlacement& pl, const Point3& o) {
    // Half-turn about X: (x, y, z) -> (x, -y, -z); then translate the
    // footprint's corner (optics x0, y0 + H), which the turn puts at
    // (x0, -(y0 + H)), to the machine corner, and z = 0 to the floor.
    const double x = o.x_mm, y = -o.y_mm, z = -o.z_mm;
    return {x - pl.optics_origin_mm.x() + pl.machine_x0_mm,
            y + pl.optics_origin_mm.y() + pl.height_mm + pl.machine_y0_mm, z + pl.floor_z_mm};
}

Point3 opticsFromMachine(const PartPlacement& pl, const Point3& m) {
    const double x = m.x_mm + pl.optics_origin_mm.x() - pl.machine_x0_mm;
    const double y = m.y_mm - pl.optics_origin_mm.y() - pl.height_mm - pl.machine_y0_mm;
    const double z = m.z_mm - pl.floor_z_mm;
    return {x, -y, -z};  // the half-turn is its own inverse
}

void checkPlacement(const Surface& s, const PartPlacement& pl, const Stock& stock, const Machine& machine,
                    const std::string& what) {
    auto mm = [](double v) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.3f", v);
        return std::string(buf);
    };
    if (s.widthMm() > machine.envelope_x_mm || s.heightMm() > machine.envelope_y_mm)
        throw InputError(what + ": the surface (" + mm(s.widthMm()) + " x " + mm(s.heightMm()) +
                         " mm) is larger than the envelope of " + machine.name + " (" + mm(machine.envelope_x_mm) +
                         " x " + mm(machine.envelope_y_mm) + " mm)");
    if (s.widthMm() > stock.size_x_mm + 1e-9 || s.heightMm() > stock.size_y_mm + 1e-9)
        throw InputError(what + ": the surface (" + mm(s.widthMm()) + " x " + mm(s.heightMm()) +
                         " mm) is larger than the stock " + stock.name + " (" + mm(stock.size_x_mm) + " x " +
                         mm(stock.size_y_mm) + " mm)");
    if (pl.machine_x0_mm < -1e-9 || pl.machine_y0_mm < -1e-9 ||
        pl.machine_x0_mm + pl.width_mm > stock.size_x_mm + 1e-9 ||
        pl.machine_y0_mm + pl.height_mm > stock.size_y_mm + 1e-9)
        throw InputError(what + ": the part placed at (" + mm(pl.machine_x0_mm) + ", " + mm(pl.machine_y0_mm) +
                         ") mm leaves the stock");
    float t_max = 0.0f;
    for (float t : s.thickness_mm) t_max = std::max(t_max, t);
    if (t_max > stock.thickness_mm)
        throw InputError(what + ": the surface is " + mm(t_max) + " mm thick, deeper than the stock " + stock.name +
                         " (" + mm(stock.thickness_mm) + " mm)");
}

Heightmap machineHeightmap(const Surface& s, const PartPlacement& pl, int margin_px, const Stock* clip) {
    const double p = s.pixel_mm;
    int left = margin_px, right = margin_px, bottom = margin_px, top = margin_px;
    if (clip) {
        auto fit = [&](double room_mm) {
            return std::clamp(static_cast<int>(std::floor(room_mm / p + 1e-9)), 0, margin_px);
        };
        left = fit(pl.machine_x0_mm);
        bottom = fit(pl.machine_y0_mm);
        right = fit(clip->size_x_mm - pl.machine_x0_mm - pl.width_mm);
        top = fit(clip->size_y_mm - pl.machine_y0_mm - pl.height_mm);
    }
    float t_min = std::numeric_limits<float>::infinity();
    for (float t : s.thickness_mm) t_min = std::min(t_min, t);
    Heightmap h(s.nx + left + right, s.ny + bottom + top, p, pl.machine_x0_mm - left * p, pl.machine_y0_mm - bottom * p,
                pl.floor_z_mm + t_min);
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i)
            h.at(i + left, (s.ny - 1 - j) + bottom) = pl.floor_z_mm + static_cast<double>(s.at(i, j));
    return h;
}

NodeGrid latticeFaceGrid(const PartPlacement& pl, double p) {
    return latticeFaceGrid(pl, p, pl.optics_origin_mm, Eigen::Vector2d(pl.width_mm, pl.height_mm));
}

NodeGrid latticeFaceGrid(const PartPlacement& pl, double p, const Eigen::Vector2d& origin,
                         const Eigen::Vector2d& size) {
    if (!(p > 0.0) || !std::isfinite(p))
        throw InputError("the as-milled face's pitch must be > 0 mm, got " + std::to_string(p));
    // The window's corners in the machine frame (y is mirrored).
    const Point3 a = machineFromOptics(pl, {origin.x(), origin.y(), 0.0});
    const Point3 b = machineFromOptics(pl, {origin.x() + size.x(), origin.y() + size.y(), 0.0});
    const double x0 = std::min(a.x_mm, b.x_mm), x1 = std::max(a.x_mm, b.x_mm);
    const double y0 = std::min(a.y_mm, b.y_mm), y1 = std::max(a.y_mm, b.y_mm);
    const long kx0 = std::lround(std::ceil(x0 / p - 1e-9)), kx1 = std::lround(std::floor(x1 / p + 1e-9));
    const long ky0 = std::lround(std::ceil(y0 / p - 1e-9)), ky1 = std::lround(std::floor(y1 / p + 1e-9));
    NodeGrid g;
    g.pixel_mm = p;
    g.nx = static_cast<int>(kx1 - kx0 + 1);
    g.ny = static_cast<int>(ky1 - ky0 + 1);
    g.x0_mm = (static_cast<double>(kx0) - 0.5) * p;
    g.y0_mm = (static_cast<double>(ky0) - 0.5) * p;
    return g;
}

Surface opticsFaceShell(const NodeGrid& g, const PartPlacement& pl, const Surface& design) {
    Surface out;
    out.nx = g.nx;
    out.ny = g.ny;
    out.pixel_mm = g.pixel_mm;
    out.base_thickness_mm = design.base_thickness_mm;
    out.ior = design.ior;
    out.distance_mm = design.distance_mm;
    out.reflective = design.reflective;
    // Sample (0, ny - 1) is machine node (0, 0); the lower-left corner is half a pitch below sample (0, 0).
    const Point3 top_left = opticsFromMachine(pl, {g.xMm(0), g.yMm(g.ny - 1), pl.floor_z_mm});
    out.origin_mm = Eigen::Vector2d(top_left.x_mm - 0.5 * g.pixel_mm, top_left.y_mm - 0.5 * g.pixel_mm);
    out.thickness_mm.assign(static_cast<std::size_t>(g.nx) * g.ny, 0.0f);
    return out;
}

void setFaceTile(Surface& shell, const PartPlacement& pl, int i0, int j0, int w, int h, const double* z) {
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i)
            shell.at(i0 + i, shell.ny - 1 - (j0 + j)) =
                static_cast<float>(z[static_cast<std::size_t>(j) * w + i] - pl.floor_z_mm);
}

Surface opticsSurface(const Heightmap& m, const PartPlacement& pl, const Surface& design) {
    const double p = design.pixel_mm;
    const double fi = (pl.machine_x0_mm - m.x0_mm) / p, fj = (pl.machine_y0_mm - m.y0_mm) / p;
    const long di = std::lround(fi), dj = std::lround(fj);
    if (std::abs(m.pixel_mm - p) > 1e-12 || std::abs(fi - di) > 1e-6 || std::abs(fj - dj) > 1e-6 || di < 0 || dj < 0 ||
        di + design.nx > m.nx || dj + design.ny > m.ny)
        throw InputError("the as-milled heightmap does not cover the part's footprint on the design's grid");
    Surface out = design;
    for (int j = 0; j < design.ny; ++j)
        for (int i = 0; i < design.nx; ++i)
            out.at(i, j) = static_cast<float>(
                m.at(static_cast<int>(di) + i, static_cast<int>(dj) + (design.ny - 1 - j)) - pl.floor_z_mm);
    return out;
}

Point3 tableFromMachine(const Stock& stock, const Point3& m) {
    return {stock.table_x_mm + m.x_mm, stock.table_y_mm + m.y_mm, stock.table_z_mm + stock.thickness_mm + m.z_mm};
}

void checkToolpathFits(const Toolpath& path, const Stock& stock, const Machine& machine) {
    auto check = [&](const Point3& p, const std::string& where) {
        const Point3 t = tableFromMachine(stock, p);
        const double eps = 1e-9;
        if (t.x_mm < -eps || t.y_mm < -eps || t.z_mm < -eps || t.x_mm > machine.envelope_x_mm + eps ||
            t.y_mm > machine.envelope_y_mm + eps || t.z_mm > machine.envelope_z_mm + eps) {
            char buf[160];
            std::snprintf(buf, sizeof buf, "%s (%.3f, %.3f, %.3f) mm on the table leaves the envelope of ",
                          where.c_str(), t.x_mm, t.y_mm, t.z_mm);
            throw InputError(buf + machine.name);
        }
    };
    check(path.park_mm, "the park position");
    for (const ToolpathPass& pass : path.passes)
        for (std::size_t k = 0; k < pass.moves.size(); ++k) {
            const ToolpathMove& m = pass.moves[k];
            check(m.to, "pass " + pass.name + " move " + std::to_string(k));
            if (m.kind != MoveKind::Rapid && m.to.z_mm < -stock.thickness_mm - 1e-9)
                throw InputError("pass " + pass.name + " move " + std::to_string(k) + " goes " +
                                 std::to_string(-stock.thickness_mm - m.to.z_mm) + " mm below the stock's floor");
        }
}

}  // namespace caustic::planner
