#include "caustic/core/lens/gradient_integration.h"

#include <fftw3.h>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <string>

#include "caustic/core/util/error.h"

namespace caustic {
namespace {

// FFTW's planner is not thread-safe; execution on fresh arrays is.
std::mutex& plannerMutex() {
    static std::mutex m;
    return m;
}

struct FftwBuffer {
    explicit FftwBuffer(std::size_t n) : data(fftw_alloc_real(n)) {
        if (!data) throw std::bad_alloc();
    }
    ~FftwBuffer() { fftw_free(data); }
    FftwBuffer(const FftwBuffer&) = delete;
    FftwBuffer& operator=(const FftwBuffer&) = delete;
    double* data;
};

void checkSize(int nx, int ny) {
    if (nx < 2 || ny < 2 || nx > 65536 || ny > 65536 || static_cast<long long>(nx) * ny > 400'000'000LL)
        throw InputError("gradient grid must be between 2 x 2 and 65536 x 65536 (400 M samples), got " +
                         std::to_string(nx) + " x " + std::to_string(ny));
}

// b = A^T d: the divergence of the edge targets.
void edgeTargets(int nx, int ny, const std::vector<double>& gx, const std::vector<double>& gy, double pitch,
                 double* b) {
    const std::size_t count = static_cast<std::size_t>(nx) * ny;
    for (std::size_t k = 0; k < count; ++k) b[k] = 0.0;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const std::size_t p = static_cast<std::size_t>(j) * nx + i;
            if (i + 1 < nx) {
                const double d = 0.5 * (gx[p] + gx[p + 1]) * pitch;
                b[p + 1] += d;
                b[p] -= d;
            }
            if (j + 1 < ny) {
                const double d = 0.5 * (gy[p] + gy[p + nx]) * pitch;
                b[p + nx] += d;
                b[p] -= d;
            }
        }
}

}  // namespace

struct GradientIntegrator::Plans {
    fftw_plan forward = nullptr;   // DCT-II (REDFT10) in both dimensions
    fftw_plan backward = nullptr;  // DCT-III (REDFT01), the inverse up to 4 nx ny
    std::vector<double> inverse_eigenvalue;
};

GradientIntegrator::GradientIntegrator(int nx, int ny) : nx_(nx), ny_(ny), plans_(std::make_unique<Plans>()) {
    checkSize(nx, ny);
    const std::size_t count = static_cast<std::size_t>(nx) * ny;
    {
        FftwBuffer a(count), b(count);
        std::lock_guard lock(plannerMutex());
        // Unaligned: integrate() executes the plans on its own buffers.
        plans_->forward =
            fftw_plan_r2r_2d(ny, nx, a.data, b.data, FFTW_REDFT10, FFTW_REDFT10, FFTW_ESTIMATE | FFTW_UNALIGNED);
        plans_->backward =
            fftw_plan_r2r_2d(ny, nx, a.data, b.data, FFTW_REDFT01, FFTW_REDFT01, FFTW_ESTIMATE | FFTW_UNALIGNED);
    }
    if (!plans_->forward || !plans_->backward) throw std::runtime_error("FFTW could not plan the DCT");
    // Eigenvalues of the free-edge grid Laplacian: (2 - 2 cos(pi k / nx)) + (2 - 2 cos(pi l / ny)),
    // folded with the 4 nx ny of an unnormalised DCT-II / DCT-III pair.
    plans_->inverse_eigenvalue.resize(count);
    for (int l = 0; l < ny; ++l)
        for (int k = 0; k < nx; ++k) {
            const double lambda =
                (2.0 - 2.0 * std::cos(std::numbers::pi * k / nx)) + (2.0 - 2.0 * std::cos(std::numbers::pi * l / ny));
            plans_->inverse_eigenvalue[static_cast<std::size_t>(l) * nx + k] =
                (k == 0 && l == 0) ? 0.0 : 1.0 / (lambda * 4.0 * nx * ny);  // the constant mode: mean 0
        }
}

GradientIntegrator::~GradientIntegrator() {
    std::lock_guard lock(plannerMutex());
    if (plans_->forward) fftw_destroy_plan(plans_->forward);
    if (plans_->backward) fftw_destroy_plan(plans_->backward);
}

double GradientIntegrator::integrate(const std::vector<double>& gx, const std::vector<double>& gy, double pitch,
                                     std::vector<double>& h) const {
    const std::size_t count = static_cast<std::size_t>(nx_) * ny_;
    if (gx.size() != count || gy.size() != count) throw std::invalid_argument("gradient field has the wrong size");
    FftwBuffer b(count), spectrum(count);
    edgeTargets(nx_, ny_, gx, gy, pitch, b.data);
    fftw_execute_r2r(plans_->forward, b.data, spectrum.data);
    for (std::size_t k = 0; k < count; ++k) spectrum.data[k] *= plans_->inverse_eigenvalue[k];
    fftw_execute_r2r(plans_->backward, spectrum.data, b.data);
    h.assign(b.data, b.data + count);
    return gradientResidual(nx_, ny_, gx, gy, pitch, h);
}

double integrateGradientsSparse(int nx, int ny, const std::vector<double>& gx, const std::vector<double>& gy,
                                double pitch, std::vector<double>& h) {
    checkSize(nx, ny);
    const int count = nx * ny;
    // Height 0 is pinned at 0 (the null space is the constant): unknown k is height k + 1.
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(static_cast<std::size_t>(count) * 5);
    auto edge = [&](int p, int q) {
        if (p > 0) entries.emplace_back(p - 1, p - 1, 1.0);
        if (q > 0) entries.emplace_back(q - 1, q - 1, 1.0);
        if (p > 0 && q > 0) {
            entries.emplace_back(p - 1, q - 1, -1.0);
            entries.emplace_back(q - 1, p - 1, -1.0);
        }
    };
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const int p = j * nx + i;
            if (i + 1 < nx) edge(p, p + 1);
            if (j + 1 < ny) edge(p, p + nx);
        }
    Eigen::SparseMatrix<double> laplacian(count - 1, count - 1);
    laplacian.setFromTriplets(entries.begin(), entries.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(laplacian);
    if (solver.info() != Eigen::Success) throw std::runtime_error("sparse factorisation failed");
    std::vector<double> b(count);
    edgeTargets(nx, ny, gx, gy, pitch, b.data());
    const Eigen::VectorXd x = solver.solve(Eigen::Map<const Eigen::VectorXd>(b.data() + 1, count - 1));
    h.assign(count, 0.0);
    double mean = 0.0;
    for (int k = 1; k < count; ++k) mean += (h[k] = x[k - 1]);
    mean /= count;
    for (double& v : h) v -= mean;
    return gradientResidual(nx, ny, gx, gy, pitch, h);
}

double gradientResidual(int nx, int ny, const std::vector<double>& gx, const std::vector<double>& gy, double pitch,
                        const std::vector<double>& h) {
    double sq = 0.0;
    std::size_t edges = 0;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const std::size_t p = static_cast<std::size_t>(j) * nx + i;
            if (i + 1 < nx) {
                const double r = (h[p + 1] - h[p]) / pitch - 0.5 * (gx[p] + gx[p + 1]);
                sq += r * r;
                ++edges;
            }
            if (j + 1 < ny) {
                const double r = (h[p + nx] - h[p]) / pitch - 0.5 * (gy[p] + gy[p + nx]);
                sq += r * r;
                ++edges;
            }
        }
    return edges ? std::sqrt(sq / edges) : 0.0;
}

}  // namespace caustic
