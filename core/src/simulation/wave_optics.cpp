#include "caustic/core/simulation/wave_optics.h"

#include <fftw3.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <sstream>
#include <string>

#include "caustic/core/util/error.h"

namespace caustic {
namespace {

std::string str(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

// fftwf's planner is not thread-safe (and has its own state, apart from fftw's).
std::mutex& plannerMutex() {
    static std::mutex m;
    return m;
}

struct FftwfBuffer {
    explicit FftwfBuffer(std::size_t n) : data(fftwf_alloc_complex(n)) {
        if (!data) throw std::bad_alloc();
    }
    ~FftwfBuffer() { fftwf_free(data); }
    FftwfBuffer(const FftwfBuffer&) = delete;
    FftwfBuffer& operator=(const FftwfBuffer&) = delete;
    fftwf_complex* data;
};

// The smallest even n >= at_least whose only prime factors are 2, 3, 5, 7
// (FFTW's fast sizes).
int fastSize(long long at_least) {
    for (long long n = std::max(2LL, at_least + (at_least & 1));; n += 2) {
        long long m = n;
        for (int p : {2, 3, 5, 7})
            while (m % p == 0) m /= p;
        if (m == 1) return static_cast<int>(std::min<long long>(n, 1LL << 30));
    }
}

// One axis of the sampling: the window's samples, their pitch, the transform's size.
struct Axis {
    int samples = 0;
    double pitch = 0.0;
    int fft = 0;
    double required = 0.0;  // the coarsest pitch that carries every landing point
};

// Bilinear splat with the tracer's conventions (pixel centres at half-integers,
// weights past the edge onto the edge pixel); (a, b) in [0, nx] x [0, ny].
void splat(std::vector<double>& image, int nx, int ny, double a, double b, double q) {
    const int c = static_cast<int>(a + 0.5) - 1, r = static_cast<int>(b + 0.5) - 1;
    const double u = a - 0.5 - c, v = b - 0.5 - r;
    const int c0 = std::max(c, 0), c1 = std::min(c + 1, nx - 1);
    const int r0 = std::max(r, 0), r1 = std::min(r + 1, ny - 1);
    image[static_cast<std::size_t>(r0) * nx + c0] += q * (1 - u) * (1 - v);
    image[static_cast<std::size_t>(r0) * nx + c1] += q * u * (1 - v);
    image[static_cast<std::size_t>(r1) * nx + c0] += q * (1 - u) * v;
    image[static_cast<std::size_t>(r1) * nx + c1] += q * u * v;
}

void checkOptions(const Surface& s, const WaveOptions& o) {
    checkSurface(s, "surface");
    const Eigen::Vector2d lo = o.window_origin_mm, size = o.window_size_mm;
    if (!lo.allFinite() || !size.allFinite() || !(size.x() > 0.0) || !(size.y() > 0.0))
        throw InputError("wave window must have a finite corner and a positive size, got " + str(size.x()) + " x " +
                         str(size.y()) + " mm at (" + str(lo.x()) + ", " + str(lo.y()) + ")");
    const double tol = 1e-9 * std::max(1.0, s.widthMm() + s.heightMm());
    const Eigen::Vector2d hi = lo + size, f0 = s.origin_mm,
                          f1 = s.origin_mm + Eigen::Vector2d(s.widthMm(), s.heightMm());
    if (lo.x() < f0.x() - tol || lo.y() < f0.y() - tol || hi.x() > f1.x() + tol || hi.y() > f1.y() + tol)
        throw InputError("wave window [" + str(lo.x()) + ", " + str(hi.x()) + "] x [" + str(lo.y()) + ", " +
                         str(hi.y()) + "] mm is not inside the surface's footprint [" + str(f0.x()) + ", " +
                         str(f1.x()) + "] x [" + str(f0.y()) + ", " + str(f1.y()) + "] mm");
    if (o.wavelengths_nm.empty()) throw InputError("wave optics needs at least one wavelength");
    for (double w : o.wavelengths_nm)
        if (!(w > 0.0) || !std::isfinite(w) || w > 1e6)
            throw InputError("wavelength must be a positive number of nm (at most 1 mm), got " + str(w));
    if (!(o.pitch_mm >= 0.0) || !std::isfinite(o.pitch_mm))
        throw InputError("wave sample pitch must be 0 (automatic) or a positive number of mm, got " + str(o.pitch_mm));
    if (o.max_samples < 16 || o.max_samples > 32768)
        throw InputError("wave transform size must be between 16 and 32768 samples per side, got " +
                         std::to_string(o.max_samples));
    if (o.normals != SurfaceNormals::bilinear && o.normals != SurfaceNormals::smooth)
        throw InputError("surface normals must be bilinear or smooth");
    const WallGrid& w = o.wall;
    if (!(w.pixel_mm > 0.0) || !std::isfinite(w.pixel_mm))
        throw InputError("wall pixel must be a positive number of mm, got " + str(w.pixel_mm));
    if (w.nx == 0 && w.ny == 0) return;
    if (w.nx < 1 || w.ny < 1 || static_cast<long long>(w.nx) * w.ny > 100'000'000LL)
        throw InputError("wall grid must have between 1 and 1e8 pixels, got " + std::to_string(w.nx) + " x " +
                         std::to_string(w.ny));
    if (!w.origin_mm.allFinite()) throw InputError("wall grid origin must be finite");
}

// Pixels of `pixel_mm` covering [lo, hi], centred on it.
WallGrid boxGrid(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double pixel_mm) {
    WallGrid g;
    g.pixel_mm = pixel_mm;
    const Eigen::Vector2d size = hi - lo;
    if (size.x() / pixel_mm * (size.y() / pixel_mm) > 1e8)
        throw InputError("wall grid of the window's light at " + str(pixel_mm) +
                         " mm pixels is larger than 1e8 pixels");
    g.nx = std::max(1, static_cast<int>(std::ceil(size.x() / pixel_mm - 1e-9)));
    g.ny = std::max(1, static_cast<int>(std::ceil(size.y() / pixel_mm - 1e-9)));
    g.origin_mm = 0.5 * (lo + hi) - 0.5 * Eigen::Vector2d(g.widthMm(), g.heightMm());
    return g;
}

}  // namespace

double finestWallPixelMm(const WaveOptions& o, double width_mm, double distance_mm) {
    if (o.wavelengths_nm.empty() || !(width_mm > 0.0))
        throw InputError("the finest wall pixel needs a wavelength and a window wider than 0 mm");
    const double lambda_max_mm = 1e-6 * *std::max_element(o.wavelengths_nm.begin(), o.wavelengths_nm.end());
    return 1.1 * 2.0 * lambda_max_mm * distance_mm / width_mm;  // the padding below, at the cap's pitch
}

WaveResult propagateWave(const Surface& s, const WaveOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    checkOptions(s, o);
    WaveResult out;
    out.distance_mm = (std::isnan(o.distance_mm) || o.distance_mm <= 0.0) ? s.distance_mm : o.distance_mm;
    const double D = out.distance_mm;
    if (!std::isfinite(D)) throw InputError("distance to the wall must be a finite number of mm, got " + str(D));

    const Eigen::Vector2d c = o.window_origin_mm + 0.5 * o.window_size_mm;
    double tc, gcx, gcy;
    sampleTracedFaceRow(s, o.normals, c.y(), c.x(), 0.0, 1, &tc, &gcx, &gcy);
    const double z = s.reflective ? D + tc : D - tc;
    if (!(z > 0.0))
        throw InputError("distance to the wall (" + str(D) + " mm) must exceed the lens's thickness at the window (" +
                         str(tc) + " mm)");
    const double sf = s.reflective ? 2.0 : s.ior - 1.0;  // phase delay per mm of T, in wavelengths' units
    const auto [lmin_nm, lmax_nm] = std::minmax_element(o.wavelengths_nm.begin(), o.wavelengths_nm.end());
    const double lambda_min = *lmin_nm * 1e-6, lambda_max = *lmax_nm * 1e-6;

    // Where the window's light lands (paraxially), from the face read at the
    // surface's own pitch.
    Eigen::Vector2d land_lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector2d land_hi = -land_lo;
    {
        const int px = std::max(2, static_cast<int>(std::ceil(o.window_size_mm.x() / s.pixel_mm)));
        const int py = std::max(2, static_cast<int>(std::ceil(o.window_size_mm.y() / s.pixel_mm)));
        const double ppx = o.window_size_mm.x() / px, ppy = o.window_size_mm.y() / py;
        std::vector<double> t(px), gx(px), gy(px);
        for (int j = 0; j < py; ++j) {
            const double y = o.window_origin_mm.y() + (j + 0.5) * ppy;
            const double x0 = o.window_origin_mm.x() + 0.5 * ppx;
            sampleTracedFaceRow(s, o.normals, y, x0, ppx, px, t.data(), gx.data(), gy.data());
            for (int i = 0; i < px; ++i) {
                const Eigen::Vector2d p(x0 + i * ppx + sf * gx[i] * z, y + sf * gy[i] * z);
                land_lo = land_lo.cwiseMin(p);
                land_hi = land_hi.cwiseMax(p);
            }
        }
    }
    // The default wall: where the rays land, and a millimetre for diffraction.
    out.wall = (o.wall.nx == 0 && o.wall.ny == 0) ? boxGrid(land_lo - Eigen::Vector2d::Constant(1.0),
                                                            land_hi + Eigen::Vector2d::Constant(1.0), o.wall.pixel_mm)
                                                  : o.wall;
    const WallGrid& wall = out.wall;
    // Every landing point and the whole wall grid must fit the transform's window.
    const double wall_x0 = wall.origin_mm.x(), wall_y0 = wall.origin_mm.y();
    const double wall_x1 = wall_x0 + wall.widthMm(), wall_y1 = wall_y0 + wall.heightMm();
    const double lx = std::max({std::abs(wall_x0 - c.x()), std::abs(wall_x1 - c.x()), std::abs(land_lo.x() - c.x()),
                                std::abs(land_hi.x() - c.x())});
    const double ly = std::max({std::abs(wall_y0 - c.y()), std::abs(wall_y1 - c.y()), std::abs(land_lo.y() - c.y()),
                                std::abs(land_hi.y() - c.y())});
    // Square samples: the finer of the two axes' needs.
    const double required = lambda_min * z / (2.0 * std::max(lx, ly));
    const double want = o.pitch_mm > 0.0 ? o.pitch_mm : std::min(0.8 * required, s.pixel_mm);
    auto axis = [&](double width, double extent) {
        Axis a;
        a.required = lambda_min * z / (2.0 * extent);
        const double n = std::ceil(width / want - 1e-9);
        a.samples = static_cast<int>(std::clamp(n, 1.0, static_cast<double>(o.max_samples)));
        a.pitch = width / a.samples;
        // Zero padding: the wall's samples at most half a pixel apart at the longest wavelength.
        const double padded = std::ceil(2.0 * lambda_max * z / (a.pitch * wall.pixel_mm));
        const long long need = static_cast<long long>(std::max<double>(a.samples, std::min(padded, 1e9)));
        a.fft = fastSize(need);
        if (a.fft > o.max_samples)
            throw InputError("wall pixel of " + str(wall.pixel_mm) + " mm is too fine for a " + str(width) +
                             " mm wave window at " + str(a.pitch * 1000.0) + " um: the transform would need " +
                             std::to_string(a.fft) + " samples a side, more than " + std::to_string(o.max_samples));
        return a;
    };
    const Axis ax = axis(o.window_size_mm.x(), lx), ay = axis(o.window_size_mm.y(), ly);
    out.pitch_mm = std::max(ax.pitch, ay.pitch);
    out.required_pitch_mm = std::min(ax.required, ay.required);
    out.samples_x = ax.samples;
    out.samples_y = ay.samples;
    out.fft_x = ax.fft;
    out.fft_y = ay.fft;
    out.window_power_mm2 = o.window_size_mm.x() * o.window_size_mm.y();

    const int nw = static_cast<int>(o.wavelengths_nm.size());
    const std::size_t pixels = static_cast<std::size_t>(wall.nx) * wall.ny;
    std::vector<std::vector<double>> images(nw);
    std::vector<double> on_wall(nw, 0.0), dropped(nw, 0.0);
    const int threads = std::max(1, std::min(omp_get_max_threads(), nw));
    const std::size_t cells = static_cast<std::size_t>(ax.fft) * ay.fft;

    // A buffer and a plan per thread, made before the parallel region (an
    // allocation failure must not happen inside it).
    std::vector<std::unique_ptr<FftwfBuffer>> buffers(threads);
    std::vector<fftwf_plan> plans(threads, nullptr);
    {
        std::lock_guard<std::mutex> lock(plannerMutex());
        for (int k = 0; k < threads; ++k) {
            buffers[k] = std::make_unique<FftwfBuffer>(cells);
            plans[k] =
                fftwf_plan_dft_2d(ay.fft, ax.fft, buffers[k]->data, buffers[k]->data, FFTW_FORWARD, FFTW_ESTIMATE);
        }
    }

#pragma omp parallel num_threads(threads)
    {
        FftwfBuffer& buffer = *buffers[omp_get_thread_num()];
        const fftwf_plan plan = plans[omp_get_thread_num()];
        std::vector<double> t(ax.samples), gx(ax.samples), gy(ax.samples);
#pragma omp for schedule(dynamic, 1)
        for (int w = 0; w < nw; ++w) {
            const double lambda = o.wavelengths_nm[w] * 1e-6, k = 2.0 * std::numbers::pi / lambda;
            const double half_x = lambda * z / (2.0 * ax.pitch), half_y = lambda * z / (2.0 * ay.pitch);
            std::fill(reinterpret_cast<float*>(buffer.data), reinterpret_cast<float*>(buffer.data) + 2 * cells, 0.0f);
            // The window's samples sit in the middle of the padded transform;
            // (-1)^(I + J) centres the spectrum, so output (m, n) lands at
            // c + ((m - N/2) px, (n - N/2) py).
            const int i0 = (ax.fft - ax.samples) / 2, j0 = (ay.fft - ay.samples) / 2;
            double drop = 0.0;
            for (int j = 0; j < ay.samples; ++j) {
                const double y = o.window_origin_mm.y() + (j + 0.5) * ay.pitch, dy = y - c.y();
                const double x0 = o.window_origin_mm.x() + 0.5 * ax.pitch;
                sampleTracedFaceRow(s, o.normals, y, x0, ax.pitch, ax.samples, t.data(), gx.data(), gy.data());
                fftwf_complex* row = buffer.data + static_cast<std::size_t>(j0 + j) * ax.fft + i0;
                for (int i = 0; i < ax.samples; ++i) {
                    const double dx = x0 + i * ax.pitch - c.x();
                    if (std::abs(dx + sf * gx[i] * z) >= half_x || std::abs(dy + sf * gy[i] * z) >= half_y) {
                        drop += 1.0;  // lands beyond the transform's window: would fold back
                        continue;
                    }
                    const double phase = std::remainder(k * sf * (t[i] - tc) + k * (dx * dx + dy * dy) / (2.0 * z),
                                                        2.0 * std::numbers::pi);
                    const double sign = ((i0 + i + j0 + j) & 1) ? -1.0 : 1.0;
                    row[i][0] = static_cast<float>(sign * std::cos(phase));
                    row[i][1] = static_cast<float>(sign * std::sin(phase));
                }
            }
            fftwf_execute_dft(plan, buffer.data, buffer.data);
            dropped[w] = drop / (static_cast<double>(ax.samples) * ay.samples);

            // Each output sample carries |G|^2 dx dy / N of power (Parseval).
            std::vector<double>& image = images[w];
            image.assign(pixels, 0.0);
            const double px = lambda * z / (ax.fft * ax.pitch), py = lambda * z / (ay.fft * ay.pitch);
            const double q = ax.pitch * ay.pitch / static_cast<double>(cells);
            const double inv_p = 1.0 / wall.pixel_mm, top = wall_y1;
            const int m0 = std::max(0, static_cast<int>(std::ceil((wall_x0 - c.x()) / px + ax.fft / 2)));
            const int m1 = std::min(ax.fft - 1, static_cast<int>(std::floor((wall_x1 - c.x()) / px + ax.fft / 2)));
            const int n0 = std::max(0, static_cast<int>(std::ceil((wall_y0 - c.y()) / py + ay.fft / 2)));
            const int n1 = std::min(ay.fft - 1, static_cast<int>(std::floor((wall_y1 - c.y()) / py + ay.fft / 2)));
            double power = 0.0;
            for (int n = n0; n <= n1; ++n) {
                const double y = c.y() + (n - ay.fft / 2) * py;
                const double b = std::clamp((top - y) * inv_p, 0.0, static_cast<double>(wall.ny));
                const fftwf_complex* row = buffer.data + static_cast<std::size_t>(n) * ax.fft;
                for (int m = m0; m <= m1; ++m) {
                    const double x = c.x() + (m - ax.fft / 2) * px;
                    const double a = std::clamp((x - wall_x0) * inv_p, 0.0, static_cast<double>(wall.nx));
                    const double e = q * (double(row[m][0]) * row[m][0] + double(row[m][1]) * row[m][1]);
                    splat(image, wall.nx, wall.ny, a, b, e);
                    power += e;
                }
            }
            on_wall[w] = power;
        }
    }
    {
        std::lock_guard<std::mutex> lock(plannerMutex());
        for (fftwf_plan p : plans) fftwf_destroy_plan(p);
    }

    // White light: the mean over the wavelengths, in their order (the same
    // image for any number of threads).
    out.irradiance = Image(wall.nx, wall.ny);
    const double norm = 1.0 / (nw * wall.pixel_mm * wall.pixel_mm);
    for (std::size_t p = 0; p < pixels; ++p) {
        double v = 0.0;
        for (int w = 0; w < nw; ++w) v += images[w][p];
        out.irradiance.pixels[p] = static_cast<float>(v * norm);
    }
    for (int w = 0; w < nw; ++w) {
        out.on_wall_power_mm2 += on_wall[w] / nw;
        out.aliased_share += dropped[w] / nw;
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

}  // namespace caustic
