#include "caustic/core/simulation/photon_tracer.h"

#include <Eigen/Geometry>

#include <omp.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>
#include <vector>

#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"
#include "caustic/core/util/rng.h"

namespace caustic {
namespace {

constexpr std::int64_t kMaxPhotons = 10'000'000'000'000;  // 1e13, a day at 100 M/s: a typo, not a job
constexpr std::int64_t kMaxWallPixels = 100'000'000;      // each thread keeps an 8-byte copy of the wall

// Four doubles: one AVX register (two SSE2 ones in the default clones). The
// smooth surface works on 4 x 4 blocks of samples, a row at a time. Vectors go
// by reference (by value would change the ABI with AVX), and the helpers are
// always inlined, so that each clone of a caller gets its instruction set.
typedef double V4 __attribute__((vector_size(32)));
typedef long long V4i __attribute__((vector_size(32)));

// Catmull-Rom on the cell from sample i to i + 1 at fraction u: the weights of
// samples i - 1 .. i + 2 for T, and for dT/du. The cubic Hermite through t[i]
// and t[i+1] whose slopes there are the central differences; u runs over
// [-1/2, 3/2] in the edge cells, which continue to the footprint's edge.
[[gnu::always_inline]] inline void catmullRom(double u, V4& w, V4& slope) {
    const V4 a = {-0.5, 1.5, -1.5, 0.5}, b = {1.0, -2.5, 2.0, -0.5}, c = {-0.5, 0.0, 0.5, 0.0},
             d = {0.0, 1.0, 0.0, 0.0};
    w = ((a * u + b) * u + c) * u + d;
    slope = ((3.0 * a) * u + 2.0 * b) * u + c;
}

// Beyond an edge the missing sample is a ghost continuing the edge linearly,
// t[-1] = 2 t[0] - t[1] (so a sampled plane stays a plane): its weight moves
// onto the two samples it is made of, and its tap (clamped to a real sample)
// carries none.
[[gnu::always_inline]] inline void foldGhosts(V4& w, bool lo, bool hi) {
    if (lo) {
        w[1] += 2.0 * w[0];
        w[2] -= w[0];
        w[0] = 0.0;
    }
    if (hi) {
        w[2] += 2.0 * w[3];
        w[1] -= w[3];
        w[3] = 0.0;
    }
}

// The thickness map as the tracer reads it (SurfaceNormals): bilinear or
// Catmull-Rom between sample centres, the edge cells continued to the
// footprint's edge.
struct Field {
    const float* t = nullptr;
    bool smooth = true;
    int nx = 0, ny = 0;
    int imax = 0, jmax = 0;  // last cell index (0 when there is a single sample along an axis)
    int di = 0, dj = 0;      // neighbour offsets: 0 along an axis with a single sample
    double ox = 0, oy = 0;   // lower-left corner of the footprint
    double p = 0, inv_p = 0;
    double x1 = 0, y1 = 0;  // upper-right corner of the footprint
    double max_slope = 0;   // bound on |grad T| over the footprint
    double t_bound = 0;     // bound on T over the footprint
    double t_max = 0;       // the largest sample

    struct Value {
        double t, gx, gy;
    };

    [[gnu::always_inline]] Value at(double x, double y) const {
        // Continuous sample coordinates (sample (i, j) at (i, j)), kept near the
        // grid so that the conversion to int stays defined far outside it.
        const double a = std::clamp((x - ox) * inv_p - 0.5, -1.0, double(nx));
        const double b = std::clamp((y - oy) * inv_p - 0.5, -1.0, double(ny));
        if (smooth) return smoothAt(a, b);
        const int i = std::clamp(static_cast<int>(a), 0, imax), j = std::clamp(static_cast<int>(b), 0, jmax);
        const double fu = a - i, fv = b - j;
        const float* r0 = t + static_cast<std::size_t>(j) * nx + i;
        const float* r1 = r0 + static_cast<std::size_t>(dj) * nx;
        const double t00 = r0[0], t10 = r0[di], t01 = r1[0], t11 = r1[di];
        const double dx0 = t10 - t00, dx1 = t11 - t01;
        const double bottom = t00 + fu * dx0, top = t01 + fu * dx1;
        return {bottom + fv * (top - bottom), (dx0 + fv * (dx1 - dx0)) * inv_p, (top - bottom) * inv_p};
    }

    // The Catmull-Rom surface at continuous sample coordinates (a, b) in
    // [-1, n]: T = sum_rows wy sum_cols wx t, one tensor-product cubic per cell.
    // The samples are taken relative to the cell's corner t[i, j], so that a
    // constant gives exactly T = t and zero slope.
    [[gnu::always_inline]] Value smoothAt(double a, double b) const {
        const int i = std::clamp(static_cast<int>(a), 0, imax), j = std::clamp(static_cast<int>(b), 0, jmax);
        const double u = a - i, v = b - j;
        V4 wx, sx, wy, sy;
        catmullRom(u, wx, sx);
        catmullRom(v, wy, sy);
        const float* corner = t + static_cast<std::ptrdiff_t>(j) * nx + i;
        const double t0 = *corner;
        V4 row[4];
        if (i >= 1 && i + 2 < nx && j >= 1 && j + 2 < ny) {
            // Inside: rows of four contiguous samples.
            for (int m = 0; m < 4; ++m) {
                const float* r = corner + static_cast<std::ptrdiff_t>(m - 1) * nx - 1;
                row[m] = V4{r[0], r[1], r[2], r[3]} - t0;
            }
        } else {
            // At an edge (or on a surface narrower than four samples): taps
            // clamped to the samples, the ghosts folded into the weights.
            foldGhosts(wx, i == 0, i + 2 >= nx);
            foldGhosts(sx, i == 0, i + 2 >= nx);
            foldGhosts(wy, j == 0, j + 2 >= ny);
            foldGhosts(sy, j == 0, j + 2 >= ny);
            const std::ptrdiff_t cols[4] = {std::max(i - 1, 0) - i, 0, std::min(i + 1, nx - 1) - i,
                                            std::min(i + 2, nx - 1) - i};
            const std::ptrdiff_t rows[4] = {std::ptrdiff_t(std::max(j - 1, 0) - j) * nx, 0,
                                            std::ptrdiff_t(std::min(j + 1, ny - 1) - j) * nx,
                                            std::ptrdiff_t(std::min(j + 2, ny - 1) - j) * nx};
            for (int m = 0; m < 4; ++m) {
                const float* r = corner + rows[m];
                row[m] = V4{r[cols[0]], r[cols[1]], r[cols[2]], r[cols[3]]} - t0;
            }
        }
        const V4 across = wy[0] * row[0] + wy[1] * row[1] + wy[2] * row[2] + wy[3] * row[3];
        const V4 slope_y = sy[0] * row[0] + sy[1] * row[1] + sy[2] * row[2] + sy[3] * row[3];
        // The three dot products at once, each summed as (x0 + x1) + (x2 + x3).
        const V4 p1 = across * wx, p2 = across * sx, p3 = slope_y * wx;
        const V4 pairs12 = __builtin_shuffle(p1, p2, V4i{0, 4, 2, 6}) + __builtin_shuffle(p1, p2, V4i{1, 5, 3, 7});
        const V4 pairs33 = __builtin_shuffle(p3, p3, V4i{0, 4, 2, 6}) + __builtin_shuffle(p3, p3, V4i{1, 5, 3, 7});
        const V4 sums =
            __builtin_shuffle(pairs12, pairs33, V4i{0, 1, 4, 5}) + __builtin_shuffle(pairs12, pairs33, V4i{2, 3, 6, 7});
        return {t0 + sums[0], sums[1] * inv_p, sums[2] * inv_p};
    }
};

// |dT/dx| <= this * max |t[i+1, j] - t[i, j]| / p on the smooth surface, and
// likewise along y: the largest sum of |weights| of the slope along a row, as
// applied to the sample differences (sum_k s_k t_k = -sum_{m<3} (s_0 + .. +
// s_m) (t_{m+1} - t_m), as sum_k s_k = 0), times the largest sum of |weights|
// across the rows. Over u in [0, 1] with or without ghosts, and the edge
// strips: u in [-1/2, 0) with the low ghost, (1, 3/2] with the high one.
double smoothSlopeFactor() {
    double slope = 0.0, across = 0.0;
    for (int folds = 0; folds < 4; ++folds)
        for (int k = 0; k <= 2000; ++k) {
            const double u = -0.5 + 2.0 * k / 2000;
            const bool lo = folds & 1, hi = folds & 2;
            if ((u < 0.0 && !lo) || (u > 1.0 && !hi)) continue;
            V4 w, s;
            catmullRom(u, w, s);
            foldGhosts(w, lo, hi);
            foldGhosts(s, lo, hi);
            slope = std::max(slope, std::abs(s[0]) + std::abs(s[0] + s[1]) + std::abs(s[0] + s[1] + s[2]));
            across = std::max(across, std::abs(w[0]) + std::abs(w[1]) + std::abs(w[2]) + std::abs(w[3]));
        }
    // Low-degree polynomials: a grid of 2000 steps misses their maxima by far
    // less than this margin. (The factor comes out at 1.5 x 2.0 x 1.01.)
    return 1.01 * slope * across;
}

// The field's geometry alone, without the scan for the bounds (which only the
// tracer's intersection needs).
Field fieldGeometry(const Surface& s, SurfaceNormals normals) {
    Field f;
    f.t = s.thickness_mm.data();
    f.smooth = normals == SurfaceNormals::smooth;
    f.nx = s.nx;
    f.ny = s.ny;
    f.imax = std::max(s.nx - 2, 0);
    f.jmax = std::max(s.ny - 2, 0);
    f.di = s.nx > 1 ? 1 : 0;
    f.dj = s.ny > 1 ? 1 : 0;
    f.ox = s.origin_mm.x();
    f.oy = s.origin_mm.y();
    f.p = s.pixel_mm;
    f.inv_p = 1.0 / s.pixel_mm;
    f.x1 = f.ox + s.widthMm();
    f.y1 = f.oy + s.heightMm();
    return f;
}

Field makeField(const Surface& s, SurfaceNormals normals) {
    Field f = fieldGeometry(s, normals);
    // The largest sample and sample-to-sample steps. Floats >= 0 order as
    // their bit patterns do, which makes the maxima integer reductions that
    // vectorise; the steps, rounded to float, are grown by far more than the
    // rounding.
    std::int32_t bt = 0, bx = 0, by = 0;
#pragma omp parallel for schedule(static) reduction(max : bt, bx, by)
    for (int j = 0; j < s.ny; ++j) {
        const float* row = s.thickness_mm.data() + static_cast<std::size_t>(j) * s.nx;
        const float* up = j + 1 < s.ny ? row + s.nx : row;
        std::int32_t rt = 0, rx = 0, ry = 0;
        for (int i = 0; i < s.nx; ++i) {
            const std::int32_t t = std::bit_cast<std::int32_t>(row[i]);
            const std::int32_t sy = std::bit_cast<std::int32_t>(std::abs(up[i] - row[i]));
            rt = rt > t ? rt : t;
            ry = ry > sy ? ry : sy;
        }
        for (int i = 0; i + 1 < s.nx; ++i) {
            const std::int32_t sx = std::bit_cast<std::int32_t>(std::abs(row[i + 1] - row[i]));
            rx = rx > sx ? rx : sx;
        }
        bt = std::max(bt, rt);
        bx = std::max(bx, rx);
        by = std::max(by, ry);
    }
    const double tmax = std::bit_cast<float>(bt);
    double mx = std::bit_cast<float>(bx) * (1.0 + 1e-6), my = std::bit_cast<float>(by) * (1.0 + 1e-6);
    auto dx = [&](int i, int j) { return double(s.at(i + 1, j)) - double(s.at(i, j)); };
    auto dy = [&](int i, int j) { return double(s.at(i, j + 1)) - double(s.at(i, j)); };
    if (f.smooth) {
        static const double factor = smoothSlopeFactor();
        f.max_slope = std::hypot(mx, my) * factor * f.inv_p;
    } else {
        // Bilinear: dT/dx is linear in y alone inside a cell, so it lies between
        // its values on the sample rows, or on the continued half-rows at the
        // footprint's top and bottom (1.5 d0 - 0.5 d1); likewise dT/dy.
        if (s.ny > 1)
            for (int i = 0; i + 1 < s.nx; ++i)
                mx = std::max({mx, std::abs(1.5 * dx(i, 0) - 0.5 * dx(i, 1)),
                               std::abs(1.5 * dx(i, s.ny - 1) - 0.5 * dx(i, s.ny - 2))});
        if (s.nx > 1)
            for (int j = 0; j + 1 < s.ny; ++j)
                my = std::max({my, std::abs(1.5 * dy(0, j) - 0.5 * dy(1, j)),
                               std::abs(1.5 * dy(s.nx - 1, j) - 0.5 * dy(s.nx - 2, j))});
        f.max_slope = std::hypot(mx, my) * f.inv_p;
    }
    // Every point of the footprint is within p / sqrt(2) of a sample, and T is
    // continuous with |grad T| <= max_slope.
    f.t_bound = tmax + f.max_slope * f.p;
    f.t_max = tmax;
    return f;
}

// The wall grid in the form the splat wants, and the fixed-point scale of the
// per-thread images: integer sums do not depend on the order of addition, so
// the image is the same, bit for bit, for any number of threads.
struct Wall {
    int nx = 0, ny = 0;
    double x0 = 0, top = 0, inv_p = 0;
    double scale = 0;  // image units (irradiance) -> integer counts
};

struct Accumulators {
    double power[6] = {};  // traced, on image, off image, TIR, lost, Fresnel-reflected
    double w = 0, wx = 0, wy = 0, wxx = 0, wxy = 0, wyy = 0;  // landing moments about the reference point
};
enum Bin { kTraced, kOnImage, kOffImage, kTir, kLost, kFresnel };

// Splats `q` (already in fixed-point units) bilinearly around (a, b), the
// landing point in pixel units (pixel centres at half-integers), known to lie
// in [0, nx] x [0, ny]; weights past the edge fall back onto the edge pixel.
inline void splat(std::int64_t* image, const Wall& w, double a, double b, double q) {
    // a, b >= 0, so truncation of a + 1/2 is the floor of a - 1/2, plus one.
    const int c = static_cast<int>(a + 0.5) - 1, r = static_cast<int>(b + 0.5) - 1;
    const double u = a - 0.5 - c, v = b - 0.5 - r;
    const int c0 = std::max(c, 0), c1 = std::min(c + 1, w.nx - 1);
    const int r0 = std::max(r, 0), r1 = std::min(r + 1, w.ny - 1);
    std::int64_t* row0 = image + static_cast<std::size_t>(r0) * w.nx;
    std::int64_t* row1 = image + static_cast<std::size_t>(r1) * w.nx;
    const double qv1 = q * v, qv0 = q - qv1;
    const double q01 = qv0 * u, q00 = qv0 - q01, q11 = qv1 * u, q10 = qv1 - q11;
    row0[c0] += static_cast<std::int64_t>(q00 + 0.5);
    row0[c1] += static_cast<std::int64_t>(q01 + 0.5);
    row1[c0] += static_cast<std::int64_t>(q10 + 0.5);
    row1[c1] += static_cast<std::int64_t>(q11 + 0.5);
}

// Everything one thread needs to trace a row.
struct Job {
    Field field;
    Wall wall;
    double eta = 1.49;        // glass over air
    double distance = 250.0;  // flat face to wall
    bool reflective = false, point = false, fresnel = false;
    Eigen::Vector3d light = Eigen::Vector3d::Zero();
    double light_norm = 1.0;           // r_c^3, r_c from the light to the lens centre: flat-face irradiance (r_c / r)^3
    double entry_transmittance = 1.0;  // collimated: Fresnel at normal incidence
    double photon_area = 0.0;          // emitting area / photons: each photon's power at irradiance 1
    double wall_pixel_area = 0.0;
    double ref_x = 0, ref_y = 0;  // moments are accumulated about this point
    double tol = 0.0;             // intersection tolerance along the ray (mm)
    std::int64_t sx = 0, sy = 0;
    double emit_x = 0, emit_y = 0;  // lower-left corner of the strata
    double stratum_w = 0, stratum_h = 0;
    std::uint64_t seed = 0;
    bool spread = false;         // a source with a size: each photon's direction drawn over its disc
    double one_minus_cos = 0.0;  // 1 - cos(the source's angular radius)
};

// Outcome of one photon's flight.
struct Flight {
    Bin bin;
    double x, y;       // landing point on the wall plane (valid for on/off image)
    double power;      // power left at the end
    double reflected;  // power lost to Fresnel reflections on the way
};

// The first point where the ray (x0, y0, 0) + s (dx, dy, -adz) meets the
// milled face z = -T inside the footprint: g(s) = s adz - T(x(s), y(s)) goes
// from < 0 (in the glass) to >= 0. When max|grad T| |d_xy| / adz < 1, g is
// monotone (s -> T(x(s))/adz is a contraction) and the whole span is one
// bracket; otherwise march in steps of at most one sample and take the first
// sign change. Either way a Newton iteration kept inside the bracket (bisection
// when it leaves it) finishes the job. Returns false if the ray leaves
// through the side first, or (starting beyond the footprint, see
// TraceOptions::emission_margin_mm) comes under the footprint already below
// the face.
[[gnu::always_inline]] inline bool intersect(const Job& job, double x0, double y0, double dx, double dy, double adz,
                                             double& x, double& y, Field::Value& hit) {
    const Field& f = job.field;
    // The span of s over which the ray is above the footprint.
    double s_in = 0.0, s_out = std::numeric_limits<double>::infinity();
    auto clip = [&](double p0, double d, double lo_edge, double hi_edge) {
        if (d == 0.0) {
            if (p0 < lo_edge || p0 > hi_edge) s_out = -1.0;
            return;
        }
        const double a = (lo_edge - p0) / d, b = (hi_edge - p0) / d;
        s_in = std::max(s_in, std::min(a, b));
        s_out = std::min(s_out, std::max(a, b));
    };
    clip(x0, dx, f.ox, f.x1);
    clip(y0, dy, f.oy, f.y1);
    const double s_floor = f.t_bound / adz;  // below every point of the face
    if (!(s_in <= s_out) || s_in >= s_floor) return false;
    const double dxy = std::sqrt(dx * dx + dy * dy);
    auto g = [&](double s, Field::Value& v) __attribute__((always_inline)) {
        v = f.at(x0 + s * dx, y0 + s * dy);
        return s * adz - v.t;
    };

    double lo = s_in, hi = std::min(s_out, s_floor);
    Field::Value v;
    const double g_in = g(s_in, v);
    if (g_in >= 0.0) {
        if (s_in > 0.0) return false;  // reached the footprint under the face: a neighbour's light
        x = x0;                        // the face touches the flat face here
        y = y0;
        hit = v;
        return true;
    }
    if (f.max_slope * dxy < adz) {
        if (s_out < s_floor) {
            Field::Value side;
            if (g(s_out, side) < 0.0) return false;  // monotone: the root lies beyond the side
        }
    } else {
        const double span = hi - s_in;
        const int steps = static_cast<int>(std::ceil(span * dxy * f.inv_p)) + 1;
        double s_prev = s_in;
        bool found = false;
        for (int k = 1; k <= steps; ++k) {
            const double s = k == steps ? hi : s_in + span * k / steps;
            Field::Value w;
            if (g(s, w) >= 0.0) {
                lo = s_prev;
                hi = s;
                found = true;
                break;
            }
            s_prev = s;
        }
        if (!found) return false;
    }
    // Safeguarded Newton in [lo, hi], g(lo) < 0 <= g(hi); start from the
    // fixed-point step of the contraction.
    double s = std::clamp(s_in - g_in / adz, lo, hi);
    const double speed = std::sqrt(dxy * dxy + adz * adz);
    for (int it = 0; it < 100; ++it) {
        const double gs = g(s, v);
        if (gs == 0.0) break;
        if (gs < 0.0)
            lo = s;
        else
            hi = s;
        const double slope = adz - (v.gx * dx + v.gy * dy);
        double next = slope > 0.0 ? s - gs / slope : 0.5 * (lo + hi);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        const bool done = std::abs(next - s) * speed <= job.tol || (hi - lo) * speed <= job.tol;
        if (done) break;
        s = next;
    }
    // The exit point is the last point evaluated: on the face by construction,
    // within the tolerance of the ray.
    x = x0 + s * dx;
    y = y0 + s * dy;
    hit = v;
    return true;
}

// Vector Snell's law: unit direction d crossing a face with unit normal n on
// the incident side (n . d < 0), index ratio eta = n_incident / n_refracted.
// Returns false on total internal reflection; cos_i and cos_t for Fresnel.
inline bool refract(const Eigen::Vector3d& d, const Eigen::Vector3d& n, double eta, Eigen::Vector3d& out, double& cos_i,
                    double& cos_t) {
    cos_i = -n.dot(d);
    const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if (k < 0.0) return false;
    cos_t = std::sqrt(k);
    out = eta * d + (eta * cos_i - cos_t) * n;
    return true;
}

// Leaves the glass (or bounces off the mirror) at (x, y, -T) travelling d, with
// `power` left; lands on the wall.
[[gnu::always_inline]] inline Flight leave(const Job& job, double x, double y, const Field::Value& h,
                                           const Eigen::Vector3d& d, double power, double reflected) {
    const Eigen::Vector3d n = Eigen::Vector3d(h.gx, h.gy, 1.0).normalized();
    Eigen::Vector3d o;
    double along;  // distance along z from the exit point to the wall
    if (job.reflective) {
        o = d - 2.0 * d.dot(n) * n;
        if (!(o.z() > 0.0)) return {kLost, 0, 0, power, reflected};
        along = (job.distance + h.t) / o.z();
    } else {
        double cos_i, cos_t;
        if (!refract(d, n, job.eta, o, cos_i, cos_t)) return {kTir, 0, 0, power, reflected};
        if (job.fresnel) {
            const double kept = power * fresnelTransmittance(job.eta, 1.0, cos_i, cos_t);
            reflected += power - kept;
            power = kept;
        }
        if (!(o.z() < 0.0)) return {kLost, 0, 0, power, reflected};
        along = (job.distance - h.t) / -o.z();
    }
    if (!(along > 0.0)) return {kLost, 0, 0, power, reflected};
    return {kOffImage, x + along * o.x(), y + along * o.y(), power, reflected};
}

// Photons go in batches through a pipeline whose arithmetic stages are plain
// loops over arrays, which the compiler vectorises (the surface lookups become
// gathers). Square roots get a loop of their own: with errno-setting sqrt (the
// default) a loop that calls it is not vectorised.
constexpr int kBatch = 256;

struct Batch {
    alignas(64) double x[kBatch];  // start on the flat face
    alignas(64) double y[kBatch];
    alignas(64) double t[kBatch];  // surface under the start point
    alignas(64) double gx[kBatch];
    alignas(64) double gy[kBatch];
    alignas(64) double c2[kBatch];  // scratch: the square root's argument, then the root
    alignas(64) double lx[kBatch];  // landing point on the wall plane
    alignas(64) double ly[kBatch];
    alignas(64) double power[kBatch];      // power left at the end
    alignas(64) double reflected[kBatch];  // power lost to Fresnel reflections
    alignas(64) double u1[kBatch];         // the source's draws (a source with a size)
    alignas(64) double u2[kBatch];
    alignas(64) std::int64_t bin[kBatch];
};

// The surface under every start point.
__attribute__((target_clones("avx2", "default"))) void lookUp(const Field& f, int n, Batch& b) {
    const float* __restrict t = f.t;
    const double ox = f.ox, oy = f.oy, inv_p = f.inv_p;
    // 32-bit indices (validate() caps the samples below 2^31): GCC 12 does
    // not vectorise the gathers with 64-bit ones.
    const int nx = f.nx, di = f.di, dj = f.dj * nx;
    const int imax = f.imax, jmax = f.jmax;
    double* __restrict bt = b.t;
    double* __restrict bgx = b.gx;
    double* __restrict bgy = b.gy;
    const double* __restrict bx = b.x;
    const double* __restrict by = b.y;
    // Start points lie in the footprint: a, c in [-1/2, n - 1/2], so the
    // conversions are defined without the clamp Field::at needs. (A clamp of
    // the double here would also stop GCC 12 from vectorising the gathers.)
    for (int k = 0; k < n; ++k) {
        const double a = (bx[k] - ox) * inv_p - 0.5, c = (by[k] - oy) * inv_p - 0.5;
        int i = static_cast<int>(a), j = static_cast<int>(c);
        i = i < 0 ? 0 : (i > imax ? imax : i);
        j = j < 0 ? 0 : (j > jmax ? jmax : j);
        const double fu = a - i, fv = c - j;
        const int at = j * nx + i;
        const double t00 = t[at], t10 = t[at + di], t01 = t[at + dj], t11 = t[at + dj + di];
        const double dx0 = t10 - t00, dx1 = t11 - t01;
        const double bottom = t00 + fu * dx0, top = t01 + fu * dx1;
        bt[k] = bottom + fv * (top - bottom);
        bgx[k] = (dx0 + fv * (dx1 - dx0)) * inv_p;
        bgy[k] = (top - bottom) * inv_p;
    }
}

// The smooth surface under every start point.
__attribute__((target_clones("avx2", "default"))) void lookUpSmooth(const Field& f, int n, Batch& b) {
    const double ox = f.ox, oy = f.oy, inv_p = f.inv_p;
    for (int k = 0; k < n; ++k) {
        // Start points lie in the footprint: no clamp needed.
        const Field::Value v = f.smoothAt((b.x[k] - ox) * inv_p - 0.5, (b.y[k] - oy) * inv_p - 0.5);
        b.t[k] = v.t;
        b.gx[k] = v.gx;
        b.gy[k] = v.gy;
    }
}

// Lens, collimated. i = -z leaves through n = (g, 1) / m, m^2 = 1 + g^2:
// cos_i = 1 / m and m cos_t = c = sqrt(1 - (eta^2 - 1) g^2). The refracted
// direction -eta z + (eta cos_i - cos_t) n steps g (eta - c) / (eta g^2 + c)
// sideways per unit of -z: one square root and one division a photon.
__attribute__((target_clones("avx2", "default"))) void refractArgument(double eta, int n, Batch& b) {
    const double k = eta * eta - 1.0;
    const double* __restrict gx = b.gx;
    const double* __restrict gy = b.gy;
    double* __restrict c2 = b.c2;
    for (int i = 0; i < n; ++i) c2[i] = 1.0 - k * (gx[i] * gx[i] + gy[i] * gy[i]);
}

void squareRoots(int n, Batch& b) {
    double* __restrict c2 = b.c2;
    for (int i = 0; i < n; ++i) c2[i] = std::sqrt(c2[i] < 0.0 ? 0.0 : c2[i]);  // c2 < 0 is TIR, flagged below
}

__attribute__((target_clones("avx2", "default"))) void refractCollimated(const Job& job, int n, Batch& b) {
    const double eta = job.eta, distance = job.distance, k = eta * eta - 1.0;
    const double p_in = job.photon_area * job.entry_transmittance, lost_in = job.photon_area - p_in;
    const bool fresnel = job.fresnel;
    const double* __restrict x = b.x;
    const double* __restrict y = b.y;
    const double* __restrict t = b.t;
    const double* __restrict gx = b.gx;
    const double* __restrict gy = b.gy;
    const double* __restrict root = b.c2;
    double* __restrict lx = b.lx;
    double* __restrict ly = b.ly;
    double* __restrict power = b.power;
    double* __restrict reflected = b.reflected;
    std::int64_t* __restrict bin = b.bin;
    for (int i = 0; i < n; ++i) {
        const double g2 = gx[i] * gx[i] + gy[i] * gy[i];
        const bool tir = 1.0 - k * g2 < 0.0;
        const double c = root[i], drop = distance - t[i];
        const double lateral = drop * (eta - c) / (eta * g2 + c);
        lx[i] = x[i] + lateral * gx[i];
        ly[i] = y[i] + lateral * gy[i];
        // Fresnel's ratios are homogeneous in the cosines: m cos_i = 1, m cos_t = c.
        const double rs = (eta - c) / (eta + c), rp = (1.0 - eta * c) / (1.0 + eta * c);
        const double out = fresnel && !tir ? p_in * (1.0 - 0.5 * (rs * rs + rp * rp)) : p_in;
        power[i] = out;
        reflected[i] = lost_in + (p_in - out);
        bin[i] = tir ? kTir : (drop > 0.0 ? kOffImage : kLost);
    }
}

// Mirror, collimated: o = i - 2 (i.n) n with i = -z and n ∝ (gx, gy, 1) is
// (2 gx, 2 gy, 1 - g^2) / (1 + g^2); it must climb to reach the wall z = +D.
__attribute__((target_clones("avx2", "default"))) void reflectCollimated(const Job& job, int n, Batch& b) {
    const double distance = job.distance, p_in = job.photon_area;
    const double* __restrict x = b.x;
    const double* __restrict y = b.y;
    const double* __restrict t = b.t;
    const double* __restrict gx = b.gx;
    const double* __restrict gy = b.gy;
    double* __restrict lx = b.lx;
    double* __restrict ly = b.ly;
    double* __restrict power = b.power;
    double* __restrict reflected = b.reflected;
    std::int64_t* __restrict bin = b.bin;
    for (int i = 0; i < n; ++i) {
        const double oz = 1.0 - (gx[i] * gx[i] + gy[i] * gy[i]);
        const double k = 2.0 * (distance + t[i]) / oz;
        lx[i] = x[i] + k * gx[i];
        ly[i] = y[i] + k * gy[i];
        power[i] = p_in;
        reflected[i] = 0.0;
        bin[i] = oz > 0.0 ? kOffImage : kLost;
    }
}

// Unit d turned by the polar angle whose cosine is 1 - u1 (1 - cos a), about
// the azimuth 2 pi u2: uniform in solid angle over the cone of half-angle a.
[[gnu::always_inline]] inline Eigen::Vector3d spread(const Eigen::Vector3d& d, double one_minus_cos, double u1,
                                                     double u2) {
    const double drop = u1 * one_minus_cos;  // 1 - cos(theta), exact for tiny angles
    const double sin_t = std::sqrt(std::max(0.0, drop * (2.0 - drop)));
    const Eigen::Vector3d e1 =
        (std::abs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(d).normalized();
    const Eigen::Vector3d e2 = d.cross(e1);
    const double phi = 2.0 * std::numbers::pi * u2;
    return (1.0 - drop) * d + sin_t * (std::cos(phi) * e1 + std::sin(phi) * e2);
}

// A point light (or, with a source size, any light): aim at (x, y, 0), turn by
// the source's draw (u1, u2), refract into the glass (or go straight on to the
// mirror), find the milled face, leave.
[[gnu::always_inline]] inline Flight flyPoint(const Job& job, double x, double y, double u1, double u2) {
    Eigen::Vector3d d(0.0, 0.0, -1.0);
    double start = job.photon_area;
    if (job.point) {
        d = Eigen::Vector3d(x - job.light.x(), y - job.light.y(), -job.light.z());
        const double r = d.norm();
        d /= r;
        start = job.photon_area * job.light_norm / (r * r * r);
    }
    if (job.spread) d = spread(d, job.one_minus_cos, u1, u2);
    double power = start, reflected = 0.0;
    if (!job.reflective) {
        const double cos_i = -d.z();
        const double sin2_t = (1.0 - cos_i * cos_i) / (job.eta * job.eta);
        const double cos_t = std::sqrt(1.0 - sin2_t);
        d = Eigen::Vector3d(d.x() / job.eta, d.y() / job.eta, -cos_t);
        if (job.fresnel) {
            power = start * fresnelTransmittance(1.0, job.eta, cos_i, cos_t);
            reflected = start - power;
        }
    }
    double hx, hy;
    Field::Value h;
    if (!intersect(job, x, y, d.x(), d.y(), -d.z(), hx, hy, h)) return {kLost, 0, 0, power, reflected};
    return leave(job, hx, hy, h, d, power, reflected);
}

// A batch of point-light photons; cloned so that the smooth surface's vector
// arithmetic (inlined all the way down) gets AVX where there is some.
__attribute__((target_clones("avx2", "default"))) void flyPoints(const Job& job, int n, Batch& b) {
    for (int i = 0; i < n; ++i) {
        const Flight fl = flyPoint(job, b.x[i], b.y[i], b.u1[i], b.u2[i]);
        b.lx[i] = fl.x;
        b.ly[i] = fl.y;
        b.power[i] = fl.power;
        b.reflected[i] = fl.reflected;
        b.bin[i] = fl.bin;
    }
}

// Per thread: the batch, the fixed-point image and the counts.
struct Worker {
    Batch batch;
    std::vector<std::int64_t> image;
    std::array<std::int64_t, 6> counts{};
};

// Bins, moments and splats: the photons' landing points in order.
void account(const Job& job, int n, const Batch& b, Worker& worker, Accumulators& acc) {
    const Wall& w = job.wall;
    const double q_scale = w.scale / job.wall_pixel_area;
    std::int64_t* image = worker.image.data();
    double traced = 0.0, fresnel = 0.0, on_power = 0.0;
    double sw = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, syy = 0.0;
    std::int64_t on = 0;
    for (int i = 0; i < n; ++i) {
        const double pw = b.power[i], x = b.lx[i], y = b.ly[i];
        traced += pw + b.reflected[i];
        fresnel += b.reflected[i];
        auto bin = static_cast<Bin>(b.bin[i]);
        if (bin == kOffImage) {
            if (std::isfinite(x) && std::isfinite(y)) {
                const double dx = x - job.ref_x, dy = y - job.ref_y;
                sw += pw;
                sx += pw * dx;
                sy += pw * dy;
                sxx += pw * dx * dx;
                sxy += pw * dx * dy;
                syy += pw * dy * dy;
                const double a = (x - w.x0) * w.inv_p, c = (w.top - y) * w.inv_p;
                if (a >= 0.0 && a <= w.nx && c >= 0.0 && c <= w.ny) {
                    splat(image, w, a, c, pw * q_scale);
                    on_power += pw;
                    ++on;
                    continue;
                }
            } else {
                bin = kLost;
            }
        }
        acc.power[bin] += pw;
        ++worker.counts[bin];
    }
    acc.power[kTraced] += traced;
    acc.power[kFresnel] += fresnel;
    acc.power[kOnImage] += on_power;
    worker.counts[kOnImage] += on;
    acc.w += sw;
    acc.wx += sx;
    acc.wy += sy;
    acc.wxx += sxx;
    acc.wxy += sxy;
    acc.wyy += syy;
}

void traceRow(const Job& job, std::int64_t row, Worker& worker, Accumulators& acc) {
    Rng rng(job.seed, static_cast<std::uint64_t>(row));
    // The source's draws from a stream of their own: the photons start where
    // they would from a point source.
    Rng source_rng(job.seed, static_cast<std::uint64_t>(row) | (std::uint64_t{1} << 63));
    const Field& f = job.field;
    Batch& b = worker.batch;
    const double y0 = job.emit_y + static_cast<double>(row) * job.stratum_h;
    for (std::int64_t col0 = 0; col0 < job.sx; col0 += kBatch) {
        const int n = static_cast<int>(std::min<std::int64_t>(kBatch, job.sx - col0));
        for (int i = 0; i < n; ++i) {
            b.x[i] = job.emit_x + (static_cast<double>(col0 + i) + rng.uniform()) * job.stratum_w;
            b.y[i] = y0 + rng.uniform() * job.stratum_h;
        }
        if (job.spread)
            for (int i = 0; i < n; ++i) {
                b.u1[i] = source_rng.uniform();
                b.u2[i] = source_rng.uniform();
            }
        if (job.point || job.spread) {
            flyPoints(job, n, b);
        } else {
            if (f.smooth)
                lookUpSmooth(f, n, b);
            else
                lookUp(f, n, b);
            if (job.reflective) {
                reflectCollimated(job, n, b);
            } else {
                refractArgument(job.eta, n, b);
                squareRoots(n, b);
                refractCollimated(job, n, b);
            }
        }
        account(job, n, b, worker, acc);
    }
}

}  // namespace

void sampleTracedFaceRow(const Surface& s, SurfaceNormals normals, double y_mm, double x0_mm, double pitch_mm, int n,
                         double* t_mm, double* gx, double* gy) {
    const Field f = fieldGeometry(s, normals);
    for (int k = 0; k < n; ++k) {
        const Field::Value v = f.at(x0_mm + k * pitch_mm, y_mm);
        t_mm[k] = v.t;
        gx[k] = v.gx;
        gy[k] = v.gy;
    }
}

double fresnelTransmittance(double n1, double n2, double cos_i, double cos_t) {
    const double a = n1 * cos_i, b = n2 * cos_t, c = n2 * cos_i, d = n1 * cos_t;
    const double rs = (a - b) / (a + b), rp = (c - d) / (c + d);
    return 1.0 - 0.5 * (rs * rs + rp * rp);
}

WallGrid footprintWallGrid(const Surface& s, double pixel_mm) {
    if (!(pixel_mm > 0.0) || !std::isfinite(pixel_mm))
        throw InputError("wall pixel must be a positive number of mm, got " + general(pixel_mm));
    auto count = [&](double length) {
        const double q = length / pixel_mm;
        const double n = std::round(q);
        return static_cast<int>(std::max(1.0, std::abs(q - n) <= 1e-9 * std::max(1.0, q) ? n : std::ceil(q)));
    };
    WallGrid g;
    g.pixel_mm = pixel_mm;
    g.nx = count(s.widthMm());
    g.ny = count(s.heightMm());
    const Eigen::Vector2d centre = s.origin_mm + 0.5 * Eigen::Vector2d(s.widthMm(), s.heightMm());
    g.origin_mm = centre - 0.5 * Eigen::Vector2d(g.widthMm(), g.heightMm());
    return g;
}

namespace {

// validate(); with `thickest` (the largest sample) the surface has already
// passed checkSurface() and been scanned.
void checkTrace(const Surface& s, const TraceOptions& o, const double* thickest_sample) {
    if (!thickest_sample) checkSurface(s, "surface");
    if (static_cast<std::int64_t>(s.nx) * s.ny > std::numeric_limits<std::int32_t>::max())
        throw InputError("surface of " + std::to_string(s.nx) + " x " + std::to_string(s.ny) +
                         " samples is larger than the tracer's limit of 2^31 samples");
    if (o.normals != SurfaceNormals::bilinear && o.normals != SurfaceNormals::smooth)
        throw InputError("surface normals must be bilinear or smooth, got " +
                         std::to_string(static_cast<int>(o.normals)));
    if (o.photons < 1 || o.photons > kMaxPhotons)
        throw InputError("photons must be between 1 and 1e13, got " + std::to_string(o.photons));
    const bool use_surface = std::isnan(o.distance_mm) || o.distance_mm <= 0.0;
    const double d = use_surface ? s.distance_mm : o.distance_mm;
    if (!std::isfinite(d)) throw InputError("distance to the wall must be a finite number of mm, got " + general(d));
    if (!s.reflective) {
        float thickest = thickest_sample ? static_cast<float>(*thickest_sample) : 0.0f;
        const auto count = static_cast<std::int64_t>(s.thickness_mm.size());
        if (!thickest_sample) {
#pragma omp parallel for schedule(static) reduction(max : thickest)
            for (std::int64_t k = 0; k < count; ++k) thickest = std::max(thickest, s.thickness_mm[k]);
        }
        if (!(d > thickest))
            throw InputError("distance to the wall (" + general(d) + " mm) must exceed the lens's thickness (" +
                             general(thickest) + " mm)");
    }
    if (!(o.source_deg >= 0.0 && o.source_deg <= kMaxSourceDeg))
        throw InputError("light source's angular diameter must be between 0 and " + general(kMaxSourceDeg) +
                         " degrees, got " + general(o.source_deg));
    if (!(o.emission_margin_mm >= 0.0) || !std::isfinite(o.emission_margin_mm))
        throw InputError("emission margin must be a finite number of mm >= 0, got " + general(o.emission_margin_mm));
    if (o.point_light) {
        if (!o.light_mm.allFinite())
            throw InputError("point light position must be finite, got (" + general(o.light_mm.x()) + ", " +
                             general(o.light_mm.y()) + ", " + general(o.light_mm.z()) + ") mm");
        if (!(o.light_mm.z() > 0.0))
            throw InputError("point light must be above the flat face (z > 0), got z = " + general(o.light_mm.z()) +
                             " mm");
    }
    const WallGrid& w = o.wall;
    if (!(w.pixel_mm > 0.0) || !std::isfinite(w.pixel_mm))
        throw InputError("wall pixel must be a positive number of mm, got " + general(w.pixel_mm));
    if (w.nx == 0 && w.ny == 0) return;
    if (w.nx < 1 || w.ny < 1)
        throw InputError("wall grid must have at least one pixel each way, got " + std::to_string(w.nx) + " x " +
                         std::to_string(w.ny));
    if (static_cast<std::int64_t>(w.nx) * w.ny > kMaxWallPixels)
        throw InputError("wall grid of " + std::to_string(w.nx) + " x " + std::to_string(w.ny) +
                         " pixels is larger than the limit of 1e8");
    if (!w.origin_mm.allFinite()) throw InputError("wall grid origin must be finite");
}

}  // namespace

void validate(const Surface& s, const TraceOptions& o) { checkTrace(s, o, nullptr); }

TraceResult tracePhotons(const Surface& surface, const TraceOptions& o, const Progress& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    // The surface first: the field's scan needs its samples to be all there.
    checkSurface(surface, "surface");
    Job job;
    job.field = makeField(surface, o.normals);
    const Field& f = job.field;
    checkTrace(surface, o, &f.t_max);
    TraceResult out;
    out.wall = (o.wall.nx == 0 && o.wall.ny == 0) ? footprintWallGrid(surface, o.wall.pixel_mm) : o.wall;
    out.distance_mm = (std::isnan(o.distance_mm) || o.distance_mm <= 0.0) ? surface.distance_mm : o.distance_mm;
    if (static_cast<std::int64_t>(out.wall.nx) * out.wall.ny > kMaxWallPixels)
        throw InputError("wall grid of " + std::to_string(out.wall.nx) + " x " + std::to_string(out.wall.ny) +
                         " pixels is larger than the limit of 1e8");

    job.eta = surface.ior;
    job.distance = out.distance_mm;
    job.reflective = surface.reflective;
    job.point = o.point_light;
    job.fresnel = o.fresnel && !surface.reflective;  // a coated mirror reflects it all
    job.light = o.light_mm;
    job.spread = o.source_deg > 0.0;
    {
        const double half = 0.5 * o.source_deg * std::numbers::pi / 180.0;
        job.one_minus_cos = 2.0 * std::sin(0.5 * half) * std::sin(0.5 * half);
    }
    const double width = surface.widthMm(), height = surface.heightMm();
    job.ref_x = f.ox + 0.5 * width;
    job.ref_y = f.oy + 0.5 * height;
    if (job.point) {
        const double rc = (Eigen::Vector3d(job.ref_x, job.ref_y, 0.0) - job.light).norm();
        // Irradiance I cos(theta) / r^2 = I h / r^3 on the flat face; 1 at the
        // centre makes it (r_c / r)^3.
        job.light_norm = rc * rc * rc;
    }
    if (job.fresnel && !job.point) job.entry_transmittance = fresnelTransmittance(1.0, job.eta, 1.0, 1.0);
    job.tol = 1e-9 * surface.pixel_mm;

    // Strata: as square as the emitting rectangle allows, about `photons` of
    // them, over the footprint (grown by the margin for a point light).
    const double margin = job.point ? o.emission_margin_mm : 0.0;
    job.emit_x = f.ox - margin;
    job.emit_y = f.oy - margin;
    const double emit_w = width + 2 * margin, emit_h = height + 2 * margin;
    const double n = static_cast<double>(o.photons);
    job.sx = std::max<std::int64_t>(1, std::llround(std::sqrt(n * emit_w / emit_h)));
    job.sy = std::max<std::int64_t>(1, std::llround(n / static_cast<double>(job.sx)));
    job.stratum_w = emit_w / static_cast<double>(job.sx);
    job.stratum_h = emit_h / static_cast<double>(job.sy);
    const std::int64_t traced = job.sx * job.sy;
    job.photon_area = emit_w * emit_h / static_cast<double>(traced);
    job.seed = o.seed;

    Wall& w = job.wall;
    w.nx = out.wall.nx;
    w.ny = out.wall.ny;
    w.x0 = out.wall.origin_mm.x();
    w.top = out.wall.origin_mm.y() + out.wall.heightMm();
    w.inv_p = 1.0 / out.wall.pixel_mm;
    job.wall_pixel_area = out.wall.pixel_mm * out.wall.pixel_mm;
    // No pixel can hold more than all the light: the traced power is at most the
    // footprint area times the largest flat-face irradiance (collimated: 1;
    // point: (r_c / h)^3 right under the light). Keep 2^61 counts for it.
    const double peak = job.point ? job.light_norm / std::pow(job.light.z(), 3) : 1.0;
    const double bound = std::max(emit_w * emit_h * peak / job.wall_pixel_area, 1e-300);
    w.scale = std::ldexp(1.0, std::min(1000, 61 - static_cast<int>(std::ceil(std::log2(bound)))));

    // Rows go in blocks whose size depends on the strata alone, each block
    // summing its own accumulators, added in order afterwards.
    const std::int64_t rows_per_block = std::max<std::int64_t>(1, (job.sy + 4095) / 4096);
    const std::int64_t blocks = (job.sy + rows_per_block - 1) / rows_per_block;
    std::vector<Accumulators> block_acc(static_cast<std::size_t>(blocks));
    const int threads = std::max(1, std::min<int>(omp_get_max_threads(), static_cast<int>(blocks)));
    const std::size_t pixels = static_cast<std::size_t>(w.nx) * w.ny;
    // One worker per thread the team may have; a call from inside another
    // parallel region gets fewer threads, and the spare workers stay empty.
    std::vector<std::unique_ptr<Worker>> workers(static_cast<std::size_t>(threads));
    for (auto& wk : workers) {
        wk = std::make_unique<Worker>();
        wk->image.assign(pixels, 0);
    }
    std::atomic<std::int64_t> blocks_done{0};

#pragma omp parallel num_threads(threads)
    {
        const int tid = omp_get_thread_num();
        Worker& worker = *workers[static_cast<std::size_t>(tid)];
#pragma omp for schedule(dynamic, 1)
        for (std::int64_t b = 0; b < blocks; ++b) {
            Accumulators acc;  // local: neighbouring blocks' sums share cache lines
            const std::int64_t end = std::min(job.sy, (b + 1) * rows_per_block);
            for (std::int64_t row = b * rows_per_block; row < end; ++row) traceRow(job, row, worker, acc);
            block_acc[static_cast<std::size_t>(b)] = acc;
            const std::int64_t done = ++blocks_done;
            if (progress && tid == 0) progress("tracing", static_cast<double>(done) / blocks);
        }
    }

    out.irradiance = Image(w.nx, w.ny);
    const double inv_scale = 1.0 / w.scale;
#pragma omp parallel for schedule(static)
    for (std::int64_t k = 0; k < static_cast<std::int64_t>(pixels); ++k) {
        std::int64_t total = 0;
        for (int t = 0; t < threads; ++t) total += workers[t]->image[k];
        out.irradiance.pixels[k] = static_cast<float>(total * inv_scale);
    }

    PhotonAccounting& a = out.accounting;
    a.traced = traced;
    for (const auto& wk : workers) {
        const auto& c = wk->counts;
        a.on_image += c[kOnImage];
        a.off_image += c[kOffImage];
        a.total_internal_reflection += c[kTir];
        a.lost += c[kLost];
    }
    Accumulators sum;
    for (const Accumulators& b : block_acc) {
        for (int k = 0; k < 6; ++k) sum.power[k] += b.power[k];
        sum.w += b.w;
        sum.wx += b.wx;
        sum.wy += b.wy;
        sum.wxx += b.wxx;
        sum.wxy += b.wxy;
        sum.wyy += b.wyy;
    }
    a.traced_power = sum.power[kTraced];
    a.on_image_power = sum.power[kOnImage];
    a.off_image_power = sum.power[kOffImage];
    a.total_internal_reflection_power = sum.power[kTir];
    a.lost_power = sum.power[kLost];
    a.fresnel_reflected_power = sum.power[kFresnel];
    if (sum.w > 0.0) {
        const double mx = sum.wx / sum.w, my = sum.wy / sum.w;
        out.mean_mm = Eigen::Vector2d(job.ref_x + mx, job.ref_y + my);
        out.cov_mm2 << sum.wxx / sum.w - mx * mx, sum.wxy / sum.w - mx * my, sum.wxy / sum.w - mx * my,
            sum.wyy / sum.w - my * my;
    }
    out.strata_x = job.sx;
    out.strata_y = job.sy;
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.photons_per_second = out.seconds > 0.0 ? traced / out.seconds : 0.0;
    return out;
}

}  // namespace caustic
