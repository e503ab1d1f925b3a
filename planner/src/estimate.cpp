#include "caustic/planner/estimate.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <deque>
#include <limits>

namespace caustic::planner {

double trapezoidTimeS(double L, double v0, double v1, double vmax, double a) {
    if (L <= 0.0) return 0.0;
    const double d_acc = (vmax * vmax - v0 * v0) / (2.0 * a), d_dec = (vmax * vmax - v1 * v1) / (2.0 * a);
    if (d_acc + d_dec <= L) return (vmax - v0) / a + (vmax - v1) / a + (L - d_acc - d_dec) / vmax;
    const double vp = std::sqrt(std::max(0.0, (2.0 * a * L + v0 * v0 + v1 * v1) / 2.0));
    return std::max(0.0, (vp - v0) / a) + std::max(0.0, (vp - v1) / a);
}

std::size_t rmlMoveBytes(const Point3& p, const Machine& m) {
    auto digits = [](long v) {
        std::size_t n = v < 0 ? 2 : 1;
        for (v = std::labs(v); v >= 10; v /= 10) ++n;
        return n;
    };
    const double s = m.rml_steps_per_mm;
    return 4 + digits(std::lround(p.x_mm * s)) + digits(std::lround(p.y_mm * s)) +
           digits(std::lround(p.z_mm * s));  // "Z" "," "," ";"
}

namespace {

struct Segment {
    double length = 0.0, vmax = 0.0;
    double ux = 0.0, uy = 0.0, uz = 0.0;
    double v_entry = 0.0, v_exit = 0.0;
    double bytes = 0.0;
    MoveKind kind = MoveKind::Cut;
};

double nominalSpeed(const ToolpathPass& pass, const Machine& m, MoveKind kind, const Segment& s) {
    double v = 0.0, cap_xy = 0.0, cap_z = 0.0;
    switch (kind) {
        case MoveKind::Rapid:
            v = std::max(pass.rapid_mm_s, 0.0);
            cap_xy = m.rapid_xy_mm_s;
            cap_z = m.rapid_z_mm_s;
            if (v <= 0.0) v = m.rapid_xy_mm_s;
            break;
        case MoveKind::Plunge:
            v = pass.plunge_feed_mm_s;
            cap_xy = m.max_feed_xy_mm_s;
            cap_z = m.max_feed_z_mm_s;
            break;
        case MoveKind::Cut:
            v = pass.feed_mm_s;
            cap_xy = m.max_feed_xy_mm_s;
            cap_z = m.max_feed_z_mm_s;
            break;
    }
    const double uxy = std::hypot(s.ux, s.uy), uz = std::abs(s.uz);
    if (uxy > 0.0) v = std::min(v, cap_xy / uxy);
    if (uz > 0.0) v = std::min(v, cap_z / uz);
    return v;
}

PassEstimate estimatePass(const ToolpathPass& pass, const Point3& from, const Machine& m, const EstimateOptions& o) {
    PassEstimate e;
    e.name = pass.name;
    e.moves = pass.moves.size();
    const double a = m.acceleration_mm_s2 * o.acceleration_scale;
    std::vector<Segment> seg;
    seg.reserve(pass.moves.size());
    Point3 at = from;
    for (const ToolpathMove& mv : pass.moves) {
        Segment s;
        s.kind = mv.kind;
        const double dx = mv.to.x_mm - at.x_mm, dy = mv.to.y_mm - at.y_mm, dz = mv.to.z_mm - at.z_mm;
        s.length = std::sqrt(dx * dx + dy * dy + dz * dz);
        s.bytes = o.bytes_per_move > 0.0 ? o.bytes_per_move : static_cast<double>(rmlMoveBytes(mv.to, m));
        e.bytes += s.bytes;
        if (s.length > 0.0) {
            s.ux = dx / s.length;
            s.uy = dy / s.length;
            s.uz = dz / s.length;
        }
        s.vmax = nominalSpeed(pass, m, mv.kind, s);
        e.distance_mm += s.length;
        (mv.kind == MoveKind::Rapid ? e.rapid_mm : e.cut_mm) += s.length;
        seg.push_back(s);
        at = mv.to;
    }
    const std::size_t n = seg.size();
    if (n == 0) return e;
    // Junction limits (grbl): between seg k-1 and seg k.
    std::vector<double> vj(n + 1, 0.0);  // vj[k]: speed at the start of seg k; vj[n] = 0
    const double delta = m.junction_deviation_mm;
    std::size_t prev = n;  // the last segment with length
    for (std::size_t k = 0; k < n; ++k) {
        if (seg[k].length == 0.0) continue;
        if (prev != n) {
            const Segment &p = seg[prev], &q = seg[k];
            const double cos_theta =
                -(p.ux * q.ux + p.uy * q.uy + p.uz * q.uz);  // theta: the angle between the moves' lines
            double v;
            if (cos_theta < -0.999999) {
                v = std::numeric_limits<double>::infinity();  // straight on
            } else if (cos_theta > 0.999999) {
                v = 0.0;  // reversal
            } else {
                const double sin_half = std::sqrt(0.5 * (1.0 - cos_theta));
                v = std::sqrt(a * delta * sin_half / (1.0 - sin_half));
            }
            vj[k] = std::min({v, p.vmax, q.vmax});
        }
        prev = k;
    }
    // Backward then forward: what deceleration and acceleration allow.
    double next = 0.0;
    for (std::size_t k = n; k-- > 0;) {
        if (seg[k].length == 0.0) continue;
        seg[k].v_exit = next;
        const double reach = std::sqrt(next * next + 2.0 * a * seg[k].length);
        seg[k].v_entry = std::min(vj[k], reach);
        next = seg[k].v_entry;
    }
    double cur = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
        if (seg[k].length == 0.0) continue;
        seg[k].v_entry = std::min(seg[k].v_entry, cur);
        const double reach = std::sqrt(cur * cur + 2.0 * a * seg[k].length);
        seg[k].v_exit = std::min(seg[k].v_exit, reach);
        cur = seg[k].v_exit;
    }
    // Times, and the link over windows of moves.
    const double capacity = linkBytesPerSecond(m);
    const std::size_t W = std::max<std::size_t>(1, o.window_moves);
    double win_t = 0.0, win_b = 0.0;
    std::deque<std::pair<double, double>> window;
    for (std::size_t k = 0; k < n; ++k) {
        const Segment& s = seg[k];
        const double t = s.length > 0.0 ? trapezoidTimeS(s.length, s.v_entry, s.v_exit, s.vmax, a) : 0.0;
        e.time_s += t;
        if (s.kind != MoveKind::Rapid) e.cut_time_s += t;
        window.emplace_back(t, s.bytes);
        win_t += t;
        win_b += s.bytes;
        if (window.size() > W) {
            win_t -= window.front().first;
            win_b -= window.front().second;
            window.pop_front();
        }
        if (window.size() == W || k + 1 == n)
            if (win_t > 0.0) e.peak_link_bytes_s = std::max(e.peak_link_bytes_s, win_b / win_t);
    }
    // Link-limited time: consecutive blocks of W moves each take the longer of motion and transfer.
    for (std::size_t k0 = 0; k0 < n; k0 += W) {
        double t = 0.0, b = 0.0;
        for (std::size_t k = k0; k < std::min(n, k0 + W); ++k) {
            const Segment& s = seg[k];
            t += s.length > 0.0 ? trapezoidTimeS(s.length, s.v_entry, s.v_exit, s.vmax, a) : 0.0;
            b += s.bytes;
        }
        e.link_limited_time_s += std::max(t, b / capacity);
    }
    e.link_bytes_s = e.time_s > 0.0 ? e.bytes / e.time_s : 0.0;
    return e;
}

}  // namespace

TimeEstimate estimateTime(const Toolpath& path, const Machine& m, const EstimateOptions& o) {
    TimeEstimate t;
    t.link_capacity_bytes_s = linkBytesPerSecond(m);
    Point3 at = path.park_mm;
    for (const ToolpathPass& pass : path.passes) {
        PassEstimate e = estimatePass(pass, at, m, o);
        t.time_s += e.time_s;
        t.distance_mm += e.distance_mm;
        t.cut_mm += e.cut_mm;
        t.link_limited_time_s += e.link_limited_time_s;
        t.passes.push_back(std::move(e));
        if (!pass.moves.empty()) at = pass.moves.back().to;
    }
    return t;
}

Calibration calibrateEstimate(const Toolpath& path, const Machine& m, double measured_s, const EstimateOptions& o) {
    auto timeAt = [&](double scale) {
        EstimateOptions q = o;
        q.acceleration_scale = scale;
        return estimateTime(path, m, q).time_s;
    };
    double lo = 1e-3, hi = 1e3;  // time(lo) >= time(hi)
    Calibration c;
    const double t_lo = timeAt(lo), t_hi = timeAt(hi);
    if (measured_s >= t_lo || measured_s <= t_hi) {
        c.acceleration_scale = measured_s >= t_lo ? lo : hi;
        c.estimated_s = measured_s >= t_lo ? t_lo : t_hi;
    } else {
        for (int it = 0; it < 80; ++it) {
            const double mid = std::sqrt(lo * hi);
            (timeAt(mid) > measured_s ? lo : hi) = mid;
        }
        c.acceleration_scale = std::sqrt(lo * hi);
        c.estimated_s = timeAt(c.acceleration_scale);
        c.exact = true;
    }
    c.acceleration_mm_s2 = m.acceleration_mm_s2 * c.acceleration_scale;
    return c;
}

}  // namespace caustic::planner
