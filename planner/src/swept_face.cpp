#include "caustic/planner/swept_face.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "caustic/core/util/error.h"

namespace caustic::planner {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The cone cutter: phi(r) = 0 for r <= rt, c (r - rt) up to rs, +infinity beyond.
struct Cone {
    double rt, rs, c;
    double phi(double r) const { return r <= rt ? 0.0 : (r > rs ? kInf : c * (r - rt)); }
    // The radius where phi reaches dz (dz >= 0), capped at the shank.
    double reach(double dz) const { return std::min(rs, rt + std::max(0.0, dz) / c); }
};

// A move prepared for the closed form: XY start, unit direction, length, slope.
struct Seg {
    double ax, ay, az;
    double ux, uy;              // unit XY direction (0, 0 for a vertical move)
    double len;                 // XY length (mm)
    double g;                   // dz per mm of XY travel (0 for a vertical move)
    double gq;                  // |g| / sqrt(c^2 - g^2) for |g| < c, +infinity otherwise
    double z_lo;                // its lowest z
    double bx0, by0, bx1, by1;  // XY box
};

Seg prepare(const TipSegment& m, const Cone& k) {
    Seg s{};
    s.ax = m.from_mm.x_mm, s.ay = m.from_mm.y_mm, s.az = m.from_mm.z_mm;
    const double dx = m.to_mm.x_mm - s.ax, dy = m.to_mm.y_mm - s.ay, dz = m.to_mm.z_mm - s.az;
    s.len = std::hypot(dx, dy);
    if (s.len > 1e-12) {
        s.ux = dx / s.len, s.uy = dy / s.len, s.g = dz / s.len;
    } else {
        s.len = 0.0;
    }
    s.gq = std::abs(s.g) < k.c ? std::abs(s.g) / std::sqrt(k.c * k.c - s.g * s.g) : kInf;
    s.z_lo = std::min(s.az, m.to_mm.z_mm);
    s.bx0 = std::min(s.ax, m.to_mm.x_mm), s.bx1 = std::max(s.ax, m.to_mm.x_mm);
    s.by0 = std::min(s.ay, m.to_mm.y_mm), s.by1 = std::max(s.ay, m.to_mm.y_mm);
    return s;
}

// The tip's height rounded to the mechanical step (step > 0).
double quantise(double z, double step) { return step * std::round(z / step); }

// Distance between two boxes.
double boxBoxDistance(double a0, double b0, double a1, double b1, double c0, double d0, double c1, double d1) {
    const double dx = std::max({c0 - a1, 0.0, a0 - c1}), dy = std::max({d0 - b1, 0.0, b0 - d1});
    return std::hypot(dx, dy);
}

// The lowest the cutter leaves at (qx, qy) along one move, if below `current`:
// min over the move of Q(z(u)) + phi(d(u)), u the XY arc length. Along the move
// d(u)^2 = e^2 + (u - uf)^2 (uf the foot of the perpendicular, e its length);
// phi is 0 while |u - uf| <= w = sqrt(rt^2 - e^2) and c (d - rt) beyond, so
// f = z + phi(d) is convex in u. For a rising move (g > 0) its minimum lies at or
// below the flat tip's lower edge uFlat = uf - w: where c |v| / d(v) = g, i.e.
// |v| = e g / sqrt(c^2 - g^2) (and at -w if that is inside the tip); clamped to the
// move. With steps Q, on each step's span the value is the step's level plus phi,
// least at the span's end nearest the tip; the spans' ends are the points where
// z crosses a half step, whose values f - step/2 are convex in their order, so
// the least is at a crossing next to the continuous minimum, or at uFlat.
// `skip_near`: leave the nodes under the flat tip (d <= rt), already evaluated.
struct Eval {
    Cone k;
    double step;
    double operator()(const Seg& s, double qx, double qy, double current, bool skip_near, double& count) const {
        const double rx = qx - s.ax, ry = qy - s.ay;
        const double uf = rx * s.ux + ry * s.uy;
        const double e = s.len > 0.0 ? std::abs(rx * s.uy - ry * s.ux) : std::hypot(rx, ry);
        const double along = uf - std::clamp(uf, 0.0, s.len);
        const double d2 = e * e + along * along;
        if (skip_near && d2 <= k.rt * k.rt) return current;
        const double dist = std::sqrt(d2);
        const double half = step > 0.0 ? 0.5 * step : 0.0;
        if (s.z_lo - half + k.phi(dist) >= current) return current;
        count += 1.0;
        if (e > k.rs) return current;
        const double vs = std::sqrt(k.rs * k.rs - e * e);
        const double lo = std::max(0.0, uf - vs), hi = std::min(s.len, uf + vs);
        if (lo > hi) return current;
        const double w = e < k.rt ? std::sqrt(k.rt * k.rt - e * e) : 0.0;
        auto phiAt = [&](double u) {
            const double v = u - uf;
            return k.phi(std::sqrt(e * e + v * v));
        };
        auto level = [&](double z) { return step > 0.0 ? quantise(z, step) : z; };
        if (s.len == 0.0) return std::min(current, level(s.z_lo) + k.phi(e));
        if (s.g == 0.0) return std::min(current, level(s.az) + phiAt(std::clamp(uf, lo, hi)));
        // The downhill side [a, b] (toward lower z) ends at the flat tip's edge.
        double u_flat, u_star, a, b;
        if (s.g > 0.0) {
            u_flat = std::clamp(uf - w, lo, hi);
            u_star = std::isfinite(s.gq) ? uf - std::max(w, e * s.gq) : -kInf;
            a = lo, b = u_flat;
        } else {
            u_flat = std::clamp(uf + w, lo, hi);
            u_star = std::isfinite(s.gq) ? uf + std::max(w, e * s.gq) : kInf;
            a = u_flat, b = hi;
        }
        u_star = std::clamp(u_star, a, b);
        const double z_star = s.az + s.g * u_star;
        double best = std::min(current, level(z_star) + phiAt(u_star));
        if (step > 0.0) {
            best = std::min(best, level(s.az + s.g * u_flat) + phiAt(u_flat));
            const double kd = std::floor(z_star / step - 0.5);
            for (double kk : {kd, kd + 1.0}) {
                const double zj = (kk + 0.5) * step;
                const double t = (zj - s.az) / s.g;
                if (t >= a && t <= b) best = std::min(best, zj - half + phiAt(t));
            }
        }
        return best;
    }
};

// Moves bucketed by the cells of a coarse grid their XY box touches (CSR).
struct Index {
    double cx0, cy0, cell;
    int ncx, ncy;
    std::vector<std::size_t> start;
    std::vector<std::uint32_t> items;
    void cellRange(double x0, double y0, double x1, double y1, int& i0, int& j0, int& i1, int& j1) const {
        i0 = std::clamp(static_cast<int>(std::floor((x0 - cx0) / cell)), 0, ncx - 1);
        j0 = std::clamp(static_cast<int>(std::floor((y0 - cy0) / cell)), 0, ncy - 1);
        i1 = std::clamp(static_cast<int>(std::floor((x1 - cx0) / cell)), 0, ncx - 1);
        j1 = std::clamp(static_cast<int>(std::floor((y1 - cy0) / cell)), 0, ncy - 1);
    }
};

}  // namespace

std::vector<TipSegment> toolpathSegments(const Toolpath& path) {
    std::vector<TipSegment> out;
    Point3 at = path.park_mm;
    for (const ToolpathPass& pass : path.passes)
        for (const ToolpathMove& m : pass.moves) {
            out.push_back({at, m.to});
            at = m.to;
        }
    return out;
}

SweptFaceStats sweepFace(const std::vector<TipSegment>& moves, const Tool& tool, const NodeGrid& grid,
                         const SweptFaceOptions& o, const FaceTileSink& sink) {
    if (tool.shape != CutterShape::Cone)
        throw InputError("the exact as-milled face models a cone cutter (flat tip and cone); '" + tool.name +
                         "' is a flat or ball end mill");
    if (grid.nx <= 0 || grid.ny <= 0 || !(grid.pixel_mm > 0.0))
        throw InputError("the as-milled face needs a grid with nodes and a pitch > 0");
    if (o.tile_px < 8)
        throw InputError("the as-milled face's tiles must be at least 8 nodes, got " + std::to_string(o.tile_px));
    if (!(o.mechanical_step_mm >= 0.0) || !std::isfinite(o.mechanical_step_mm))
        throw InputError("the mechanical step must be >= 0 mm, got " + std::to_string(o.mechanical_step_mm));
    const Cone k{0.5 * tool.tip_diameter_mm, footprintRadius(tool), 1.0 / std::tan(0.5 * tool.cone_angle_rad)};
    const double half = 0.5 * o.mechanical_step_mm;
    const double p = grid.pixel_mm;
    const int T = o.tile_px;

    // The moves that reach below the top, near enough to the grid.
    const double gx0 = grid.x0_mm - k.rs, gy0 = grid.y0_mm - k.rs;
    const double gx1 = grid.x0_mm + grid.nx * p + k.rs, gy1 = grid.y0_mm + grid.ny * p + k.rs;
    std::vector<Seg> segs;
    for (const TipSegment& m : moves) {
        const Seg s = prepare(m, k);
        if (s.z_lo - half >= o.top_z_mm) continue;
        if (s.bx1 < gx0 || s.bx0 > gx1 || s.by1 < gy0 || s.by0 > gy1) continue;
        segs.push_back(s);
    }
    Index idx;
    idx.cell =
        std::max(T * p, 0.25 * k.rs);  // about a tile, never so fine that the shank's reach spans a million cells
    idx.cx0 = gx0, idx.cy0 = gy0;
    idx.ncx = std::max(1, static_cast<int>(std::ceil((gx1 - gx0) / idx.cell)));
    idx.ncy = std::max(1, static_cast<int>(std::ceil((gy1 - gy0) / idx.cell)));
    idx.start.assign(static_cast<std::size_t>(idx.ncx) * idx.ncy + 1, 0);
    auto eachCell = [&](const Seg& s, auto&& f) {
        int i0, j0, i1, j1;
        idx.cellRange(s.bx0, s.by0, s.bx1, s.by1, i0, j0, i1, j1);
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) f(static_cast<std::size_t>(j) * idx.ncx + i);
    };
    for (const Seg& s : segs) eachCell(s, [&](std::size_t c) { ++idx.start[c + 1]; });
    for (std::size_t c = 1; c < idx.start.size(); ++c) idx.start[c] += idx.start[c - 1];
    idx.items.resize(idx.start.back());
    {
        std::vector<std::size_t> fill(idx.start.begin(), idx.start.end() - 1);
        for (std::size_t n = 0; n < segs.size(); ++n)
            eachCell(segs[n], [&](std::size_t c) { idx.items[fill[c]++] = static_cast<std::uint32_t>(n); });
    }

    const int tiles_x = (grid.nx + T - 1) / T, tiles_y = (grid.ny + T - 1) / T;
    const long tiles = static_cast<long>(tiles_x) * tiles_y;
    SweptFaceStats stats;
    stats.tiles = tiles;
    stats.tile_px = T;
    stats.segments = segs.size();
    stats.tile_bytes = static_cast<std::size_t>(T) * T * sizeof(double);
    const Eval eval{k, o.mechanical_step_mm};
    constexpr int B = 8;  // block of nodes whose maximum bounds the far moves
    const int threads = o.threads > 0 ? o.threads : omp_get_max_threads();
    double evaluations = 0.0;
    std::size_t max_candidates = 0;

#pragma omp parallel num_threads(threads) reduction(+ : evaluations) reduction(max : max_candidates)
    {
        std::vector<double> z(static_cast<std::size_t>(T) * T);
        std::vector<double> block_max(static_cast<std::size_t>((T + B - 1) / B) * ((T + B - 1) / B));
        std::vector<long> seen(segs.size(), -1);
        std::vector<std::pair<double, std::uint32_t>> cand;
#pragma omp for schedule(dynamic, 1)
        for (long t = 0; t < tiles; ++t) {
            const int ti = static_cast<int>(t % tiles_x), tj = static_cast<int>(t / tiles_x);
            const int i0 = ti * T, j0 = tj * T;
            const int w = std::min(T, grid.nx - i0), h = std::min(T, grid.ny - j0);
            const double x0 = grid.xMm(i0), y0 = grid.yMm(j0), x1 = grid.xMm(i0 + w - 1), y1 = grid.yMm(j0 + h - 1);
            std::fill(z.begin(), z.begin() + static_cast<std::size_t>(w) * h, o.top_z_mm);

            // Every move within the shank's reach of the tile, with a lower bound of what it can leave there.
            cand.clear();
            int ci0, cj0, ci1, cj1;
            idx.cellRange(x0 - k.rs, y0 - k.rs, x1 + k.rs, y1 + k.rs, ci0, cj0, ci1, cj1);
            for (int cj = cj0; cj <= cj1; ++cj)
                for (int ci = ci0; ci <= ci1; ++ci) {
                    const std::size_t c = static_cast<std::size_t>(cj) * idx.ncx + ci;
                    for (std::size_t q = idx.start[c]; q < idx.start[c + 1]; ++q) {
                        const std::uint32_t n = idx.items[q];
                        if (seen[n] == t) continue;
                        seen[n] = t;
                        const Seg& s = segs[n];
                        const double d = boxBoxDistance(s.bx0, s.by0, s.bx1, s.by1, x0, y0, x1, y1);
                        if (d > k.rs) continue;
                        cand.emplace_back(s.z_lo - half + k.phi(d), n);
                    }
                }
            max_candidates = std::max(max_candidates, cand.size());

            // Nodes range of a box grown by r, clipped to the tile.
            auto nodeRange = [&](const Seg& s, double r, int& a0, int& b0, int& a1, int& b1) {
                a0 = std::max(i0, static_cast<int>(std::ceil((s.bx0 - r - grid.x0_mm) / p - 0.5)));
                a1 = std::min(i0 + w - 1, static_cast<int>(std::floor((s.bx1 + r - grid.x0_mm) / p - 0.5)));
                b0 = std::max(j0, static_cast<int>(std::ceil((s.by0 - r - grid.y0_mm) / p - 0.5)));
                b1 = std::min(j0 + h - 1, static_cast<int>(std::floor((s.by1 + r - grid.y0_mm) / p - 0.5)));
            };
            // 1. Near: every node under a move's flat tip.
            for (const auto& [lb, n] : cand) {
                const Seg& s = segs[n];
                int a0, b0, a1, b1;
                nodeRange(s, k.rt, a0, b0, a1, b1);
                for (int j = b0; j <= b1; ++j) {
                    double* row = z.data() + static_cast<std::size_t>(j - j0) * w - i0;
                    const double y = grid.yMm(j);
                    for (int i = a0; i <= a1; ++i) {
                        const double x = grid.xMm(i);
                        const double rx = x - s.ax, ry = y - s.ay;
                        const double uf = rx * s.ux + ry * s.uy;
                        const double e = s.len > 0.0 ? std::abs(rx * s.uy - ry * s.ux) : std::hypot(rx, ry);
                        const double along = uf - std::clamp(uf, 0.0, s.len);
                        if (e * e + along * along > k.rt * k.rt) continue;
                        row[i] = eval(s, x, y, row[i], false, evaluations);
                    }
                }
            }
            // 2. Far: the cone of moves whose bound can still beat a node, nearest bounds first.
            const int nbx = (w + B - 1) / B, nby = (h + B - 1) / B;
            double tile_max = -kInf;
            for (int bj = 0; bj < nby; ++bj)
                for (int bi = 0; bi < nbx; ++bi) {
                    double m = -kInf;
                    for (int j = bj * B; j < std::min(h, bj * B + B); ++j)
                        for (int i = bi * B; i < std::min(w, bi * B + B); ++i)
                            m = std::max(m, z[static_cast<std::size_t>(j) * w + i]);
                    block_max[static_cast<std::size_t>(bj) * nbx + bi] = m;
                    tile_max = std::max(tile_max, m);
                }
            std::sort(cand.begin(), cand.end());
            for (const auto& [lb, n] : cand) {
                if (lb >= tile_max) break;
                const Seg& s = segs[n];
                const double zl = s.z_lo - half;
                int a0, b0, a1, b1;
                nodeRange(s, k.reach(tile_max - zl), a0, b0, a1, b1);
                if (a0 > a1 || b0 > b1) continue;
                for (int bj = (b0 - j0) / B; bj <= (b1 - j0) / B; ++bj)
                    for (int bi = (a0 - i0) / B; bi <= (a1 - i0) / B; ++bi) {
                        const int ja = j0 + bj * B, jb = std::min(j0 + h, ja + B) - 1;
                        const int ia = i0 + bi * B, ib = std::min(i0 + w, ia + B) - 1;
                        const double d = boxBoxDistance(s.bx0, s.by0, s.bx1, s.by1, grid.xMm(ia), grid.yMm(ja),
                                                        grid.xMm(ib), grid.yMm(jb));
                        if (zl + k.phi(d) >= block_max[static_cast<std::size_t>(bj) * nbx + bi]) continue;
                        for (int j = std::max(ja, b0); j <= std::min(jb, b1); ++j) {
                            double* row = z.data() + static_cast<std::size_t>(j - j0) * w - i0;
                            for (int i = std::max(ia, a0); i <= std::min(ib, a1); ++i)
                                row[i] = eval(s, grid.xMm(i), grid.yMm(j), row[i], true, evaluations);
                        }
                    }
            }
            sink(i0, j0, w, h, z.data());
        }
    }
    stats.evaluations = evaluations;
    stats.max_tile_candidates = max_candidates;
    return stats;
}

Heightmap sweptFace(const std::vector<TipSegment>& moves, const Tool& tool, const NodeGrid& grid,
                    const SweptFaceOptions& options, SweptFaceStats* stats) {
    Heightmap out(grid.nx, grid.ny, grid.pixel_mm, grid.x0_mm, grid.y0_mm, options.top_z_mm);
    const SweptFaceStats s = sweepFace(moves, tool, grid, options, [&](int i0, int j0, int w, int h, const double* z) {
        for (int j = 0; j < h; ++j)
            std::copy(z + static_cast<std::size_t>(j) * w, z + static_cast<std::size_t>(j + 1) * w,
                      &out.at(i0, j0 + j));
    });
    if (stats) *stats = s;
    return out;
}

}  // namespace caustic::planner
