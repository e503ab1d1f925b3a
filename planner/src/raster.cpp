#include "caustic/planner/raster.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <functional>
#include <limits>

namespace caustic::planner {

double effectiveStepoverMm(double stepover_mm, double pixel_mm) {
    return std::max(1.0, std::round(stepover_mm / pixel_mm)) * pixel_mm;
}

std::vector<int> rasterLines(const Heightmap& g, char axis, double stepover_mm) {
    const int n = axis == 'x' ? g.ny : g.nx;
    const int step = static_cast<int>(std::lround(effectiveStepoverMm(stepover_mm, g.pixel_mm) / g.pixel_mm));
    std::vector<int> lines;
    for (int l = 0; l < n; l += step) lines.push_back(l);
    if (!lines.empty() && lines.back() != n - 1) lines.push_back(n - 1);
    return lines;
}

SimplifiedRun simplifyOneSided(const std::vector<double>& s, const std::vector<double>& z, double tol) {
    assert(s.size() == z.size() && !s.empty());
    const int n = static_cast<int>(s.size());
    SimplifiedRun out;
    out.index.push_back(0);
    out.z_mm.push_back(z[0]);
    if (n == 1) return out;
    if (!(tol > 0.0)) {
        for (int k = 1; k < n; ++k) {
            out.index.push_back(k);
            out.z_mm.push_back(z[k]);
        }
        return out;
    }
    // Keep a hair above the path so rounding in the interpolation never dips below it.
    const double lift = std::min(1e-9, 0.01 * tol);
    const double band = tol - lift;
    int a = 0;
    double va = z[0];
    double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
    double lo_exact = lo;  // the lower bound without the lift: a run may end on the path itself
    for (int k = a + 1; k < n; ++k) {
        const double ds = std::abs(s[k] - s[a]);  // s is monotone: distance along the run
        // Slopes through (s_a, va) that keep sample k inside [z + lift, z + tol].
        const double l = (z[k] + lift - va) / ds, h = (z[k] + lift + band - va) / ds, l0 = (z[k] - va) / ds;
        const double nlo = std::max(lo, l), nhi = std::min(hi, h);
        const bool last = k == n - 1;
        if (last) {
            // The run ends exactly on the path: the slope to (s_last, z_last) must fit the corridor so far.
            const double exact = (z[k] - va) / ds;
            if (exact >= lo_exact && exact <= hi) {
                out.index.push_back(k);
                out.z_mm.push_back(z[k]);
                break;
            }
        }
        if (nlo > nhi || last) {
            // Close the segment at k - 1 (slope in the corridor), then restart there.
            const int e = k - 1;
            if (e > a) {
                const double slope = 0.5 * (lo + hi);
                const double ve = std::clamp(va + slope * std::abs(s[e] - s[a]), z[e] + lift, z[e] + tol);
                out.index.push_back(e);
                out.z_mm.push_back(ve);
                a = e;
                va = ve;
            }
            if (last) {
                out.index.push_back(k);
                out.z_mm.push_back(z[k]);
                break;
            }
            lo = lo_exact = -std::numeric_limits<double>::infinity();
            hi = std::numeric_limits<double>::infinity();
            k = a;  // the loop's ++k revisits a + 1 from the new anchor
            continue;
        }
        lo = nlo;
        hi = nhi;
        lo_exact = std::max(lo_exact, l0);
    }
    return out;
}

namespace {

// The raster's geometry over a grid: line l, sample k along it.
struct Lines {
    const Heightmap& g;
    char axis;
    int along() const { return axis == 'x' ? g.nx : g.ny; }
    double x(int l, int k) const { return axis == 'x' ? g.xMm(k) : g.xMm(l); }
    double y(int l, int k) const { return axis == 'x' ? g.yMm(l) : g.yMm(k); }
    double s(int k) const { return axis == 'x' ? g.xMm(k) : g.yMm(k); }      // along a line
    double cross(int l) const { return axis == 'x' ? g.yMm(l) : g.xMm(l); }  // across lines
};

using ZFun = std::function<double(int l, int k)>;

struct Emitter {
    ToolpathPass& pass;
    const Lines& lines;
    const ZFun& z;
    const RasterOptions& o;
    double safe_z;

    void move(MoveKind kind, double x, double y, double zz) { pass.moves.push_back({kind, {x, y, zz}}); }

    // A run along line l from sample k0 to k1 (inclusive); the tip is at its start.
    void alongLine(int l, int k0, int k1) {
        const int step = k1 >= k0 ? 1 : -1;
        std::vector<double> s, zz;
        for (int k = k0;; k += step) {
            s.push_back(lines.s(k));
            zz.push_back(z(l, k));
            if (k == k1) break;
        }
        const SimplifiedRun r = simplifyOneSided(s, zz, o.tolerance_mm);
        for (std::size_t m = 1; m < r.index.size(); ++m) {
            const int k = k0 + step * r.index[m];
            move(MoveKind::Cut, lines.x(l, k), lines.y(l, k), r.z_mm[m]);
        }
    }
    // A link across lines at sample k, from line l0 to l1.
    void acrossLines(int k, int l0, int l1) {
        const int step = l1 >= l0 ? 1 : -1;
        std::vector<double> s, zz;
        for (int l = l0;; l += step) {
            s.push_back(lines.cross(l));
            zz.push_back(z(l, k));
            if (l == l1) break;
        }
        const SimplifiedRun r = simplifyOneSided(s, zz, o.tolerance_mm);
        for (std::size_t m = 1; m < r.index.size(); ++m) {
            const int l = l0 + step * r.index[m];
            move(MoveKind::Cut, lines.x(l, k), lines.y(l, k), r.z_mm[m]);
        }
    }
    void approach(int l, int k) {
        move(MoveKind::Rapid, lines.x(l, k), lines.y(l, k), safe_z);
        move(MoveKind::Plunge, lines.x(l, k), lines.y(l, k), z(l, k));
    }
    void retract() {
        const Point3 at = pass.moves.back().to;
        move(MoveKind::Rapid, at.x_mm, at.y_mm, safe_z);
    }

    // Lines cut one after the other; zig-zag links neighbours in the chain.
    void chain(const std::vector<int>& ls) {
        const int n = lines.along();
        bool forward = true;
        for (std::size_t c = 0; c < ls.size(); ++c) {
            const int l = ls[c];
            const int k0 = forward ? 0 : n - 1, k1 = forward ? n - 1 : 0;
            if (c == 0 || !o.zigzag) {
                if (c > 0) retract();
                approach(l, k0);
            } else {
                acrossLines(k0, ls[c - 1], l);
            }
            alongLine(l, k0, k1);
            if (o.zigzag) forward = !forward;
        }
        if (!ls.empty()) retract();
    }
};

ToolpathPass passHeader(const char* name, const CuttingConditions& c, const Machine& m, const RasterOptions& o,
                        const Heightmap& g) {
    ToolpathPass p;
    p.name = name;
    p.raster_axis = o.axis;
    p.stepover_mm = effectiveStepoverMm(c.stepover_mm, g.pixel_mm);
    p.feed_mm_s = std::min(c.feed_mm_s, m.max_feed_xy_mm_s);
    p.plunge_feed_mm_s = std::min(c.plunge_feed_mm_s, m.max_feed_z_mm_s);
    p.rapid_mm_s = m.rapid_xy_mm_s;
    p.spindle_rpm = std::clamp(c.spindle_rpm, m.spindle_min_rpm, m.spindle_max_rpm);
    p.safe_z_mm = o.top_z_mm + m.safe_z_mm;
    return p;
}

}  // namespace

ToolpathPass planFinePass(const Heightmap& comp, const Tool& tool, const Machine& machine, const RasterOptions& o) {
    assert(o.axis == 'x' || o.axis == 'y');
    ToolpathPass pass = passHeader("fine", tool.fine, machine, o, comp);
    const Lines lines{comp, o.axis};
    const ZFun z = [&](int l, int k) { return o.axis == 'x' ? comp.at(k, l) : comp.at(l, k); };
    Emitter e{pass, lines, z, o, pass.safe_z_mm};
    e.chain(rasterLines(comp, o.axis, tool.fine.stepover_mm));
    return pass;
}

ToolpathPass planDraftPass(const Heightmap& comp, const Tool& tool, const Machine& machine, const RasterOptions& o) {
    assert(o.axis == 'x' || o.axis == 'y');
    ToolpathPass pass = passHeader("draft", tool.draft, machine, o, comp);
    const double leave = tool.draft.leave_mm;
    auto target = [&](int l, int k) { return (o.axis == 'x' ? comp.at(k, l) : comp.at(l, k)) + leave; };
    double lowest = std::numeric_limits<double>::infinity();
    for (double v : comp.z_mm) lowest = std::min(lowest, v + leave);
    assert(std::isfinite(lowest));
    const double depth = o.top_z_mm - lowest;
    if (!(depth > 0.0)) return pass;  // nothing to rough out
    const int layers = static_cast<int>(std::ceil(depth / tool.draft.max_layer_mm - 1e-9));
    const std::vector<int> all = rasterLines(comp, o.axis, tool.draft.stepover_mm);
    const Lines lines{comp, o.axis};
    const int n = lines.along();
    double above = o.top_z_mm;
    for (int k = 1; k <= layers; ++k) {
        const double level = k == layers ? lowest : o.top_z_mm - depth * k / layers;
        pass.layer_z_mm.push_back(level);
        pass.layer_first_move.push_back(pass.moves.size());
        const ZFun z = [&](int l, int kk) { return std::max(target(l, kk), level); };
        // The lines with something to cut in this layer, in chains of neighbours.
        std::vector<int> chain;
        Emitter e{pass, lines, z, o, pass.safe_z_mm};
        for (std::size_t c = 0; c < all.size(); ++c) {
            bool needed = false;
            for (int kk = 0; kk < n && !needed; ++kk) needed = target(all[c], kk) < above - 1e-9;
            if (needed) {
                chain.push_back(all[c]);
            } else if (!chain.empty()) {
                e.chain(chain);
                chain.clear();
            }
        }
        e.chain(chain);
        above = level;
    }
    return pass;
}

ToolpathPass planRestDraftPass(const Heightmap& comp, const Heightmap& touch, const Tool& tool, const Machine& machine,
                               const RasterOptions& o, const RestOptions& rest) {
    assert(o.axis == 'x' || o.axis == 'y');
    assert(comp.sameGrid(touch));
    ToolpathPass pass = passHeader("rest", tool.draft, machine, o, comp);
    const double leave = tool.draft.leave_mm, p = comp.pixel_mm, safe = pass.safe_z_mm;
    auto node = [&](const Heightmap& h, int l, int k) { return o.axis == 'x' ? h.at(k, l) : h.at(l, k); };
    double lowest = std::numeric_limits<double>::infinity();
    for (double v : comp.z_mm) lowest = std::min(lowest, v + leave);
    const double depth = o.top_z_mm - lowest;
    if (!(depth > 0.0)) return pass;
    const int layers = static_cast<int>(std::ceil(depth / tool.draft.max_layer_mm - 1e-9));
    const std::vector<int> all = rasterLines(comp, o.axis, tool.draft.stepover_mm);
    const Lines lines{comp, o.axis};
    const int n = lines.along();
    const int bridge_px = static_cast<int>(std::lround(rest.bridge_mm / p));

    // The highest of a map over the nodes around a point (x, y): the removal places the tip at the nearest.
    auto around = [&](const Heightmap& h, double x, double y) {
        const int i0 = static_cast<int>(std::floor((x - h.x0_mm) / p - 0.5)),
                  j0 = static_cast<int>(std::floor((y - h.y0_mm) / p - 0.5));
        double m = -std::numeric_limits<double>::infinity();
        for (int j = std::max(0, j0); j <= std::min(h.ny - 1, j0 + 1); ++j)
            for (int i = std::max(0, i0); i <= std::min(h.nx - 1, i0 + 1); ++i) m = std::max(m, h.at(i, j));
        return m;
    };
    auto samples = [&](const Point3& a, const Point3& b) {
        return std::max(1, static_cast<int>(std::ceil(std::hypot(b.x_mm - a.x_mm, b.y_mm - a.y_mm) / p)));
    };
    // A straight feed move from a to b that stays above the draft's target (comp + leave) everywhere along it.
    auto aboveTarget = [&](const Point3& a, const Point3& b) {
        const int m = samples(a, b);
        for (int s = 0; s <= m; ++s) {
            const double t = static_cast<double>(s) / m;
            const double z = a.z_mm + t * (b.z_mm - a.z_mm);
            if (z < around(comp, a.x_mm + t * (b.x_mm - a.x_mm), a.y_mm + t * (b.y_mm - a.y_mm)) + leave) return false;
        }
        return true;
    };
    // The height that clears the material along a -> b in XY.
    auto clearOver = [&](const Point3& a, const Point3& b) {
        const int m = samples(a, b);
        double h = -std::numeric_limits<double>::infinity();
        for (int s = 0; s <= m; ++s) {
            const double t = static_cast<double>(s) / m;
            h = std::max(h, around(touch, a.x_mm + t * (b.x_mm - a.x_mm), a.y_mm + t * (b.y_mm - a.y_mm)));
        }
        return h + rest.clearance_mm;
    };
    auto emit = [&](MoveKind kind, const Point3& q) { pass.moves.push_back({kind, q}); };
    auto reach = [&](const Point3& q) {
        if (pass.moves.empty()) {
            emit(MoveKind::Rapid, {q.x_mm, q.y_mm, safe});
        } else {
            const Point3 cur = pass.moves.back().to;
            if (std::hypot(q.x_mm - cur.x_mm, q.y_mm - cur.y_mm) <= rest.bridge_mm && aboveTarget(cur, q)) {
                emit(MoveKind::Cut, q);
                return;
            }
            const double h = std::min(safe, std::max(cur.z_mm, clearOver(cur, q)));
            if (h > cur.z_mm) emit(MoveKind::Rapid, {cur.x_mm, cur.y_mm, h});
            emit(MoveKind::Rapid, {q.x_mm, q.y_mm, h});
        }
        const double h = pass.moves.back().to.z_mm;
        const double down = std::max(q.z_mm, around(touch, q.x_mm, q.y_mm) + rest.clearance_mm);
        if (down < h) emit(MoveKind::Rapid, {q.x_mm, q.y_mm, down});
        emit(MoveKind::Plunge, q);
    };

    std::vector<double> prev(static_cast<std::size_t>(all.size()) * n, o.top_z_mm);  // the previous layer's path
    for (int layer = 1; layer <= layers; ++layer) {
        const double level = layer == layers ? lowest : o.top_z_mm - depth * layer / layers;
        pass.layer_z_mm.push_back(level);
        pass.layer_first_move.push_back(pass.moves.size());
        const ZFun z = [&](int l, int k) { return std::max(node(comp, l, k) + leave, level); };
        Emitter e{pass, lines, z, o, safe};
        bool forward = true;
        for (std::size_t c = 0; c < all.size(); ++c) {
            const int l = all[c];
            double* before = prev.data() + c * n;
            // Runs of samples to cut, each a sample wider, joined across short gaps.
            std::vector<std::pair<int, int>> runs;
            for (int k = 0; k < n; ++k) {
                const double zk = z(l, k);
                const bool need = zk < std::min(node(touch, l, k), before[k]) - rest.tolerance_mm;
                before[k] = zk;
                if (!need) continue;
                const int a = std::max(0, k - 1), b = std::min(n - 1, k + 1);
                if (!runs.empty() && a - runs.back().second <= bridge_px)
                    runs.back().second = b;
                else
                    runs.push_back({a, b});
            }
            if (runs.empty()) continue;
            if (!forward) {
                std::reverse(runs.begin(), runs.end());
                for (auto& r : runs) std::swap(r.first, r.second);
            }
            for (const auto& [k0, k1] : runs) {
                reach({lines.x(l, k0), lines.y(l, k0), z(l, k0)});
                e.alongLine(l, k0, k1);
            }
            if (o.zigzag) forward = !forward;
        }
    }
    if (!pass.moves.empty()) {
        const Point3 at = pass.moves.back().to;
        emit(MoveKind::Rapid, {at.x_mm, at.y_mm, safe});
    }
    return pass;
}

}  // namespace caustic::planner
