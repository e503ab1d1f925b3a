#pragma once
// Heights from slopes: the least-squares (Poisson) integration of a sampled
// gradient field (docs/optics.md §4.6).
//
// The unknowns are heights h on an nx x ny grid of pitch p. Each edge between
// neighbours asks h_q - h_p = p (g_p + g_q) / 2 (the two samples' mean slope
// along the edge). The least-squares solution solves L h = b with L the grid
// graph's Laplacian; it is defined up to a constant, fixed by mean(h) = 0.

#include <memory>
#include <vector>

namespace caustic {

// Solves the normal equations exactly with the discrete cosine transform,
// which diagonalises the Laplacian of a grid with free edges: O(n log n) per
// field instead of a sparse factorisation. Keeps the plan; `integrate` is
// const and may be called from several threads at once.
class GradientIntegrator {
  public:
    GradientIntegrator(int nx, int ny);
    ~GradientIntegrator();
    GradientIntegrator(const GradientIntegrator&) = delete;
    GradientIntegrator& operator=(const GradientIntegrator&) = delete;

    // gx, gy, h: nx * ny values, row-major (row j holds y index j). Returns
    // the RMS slope residual over all edges.
    double integrate(const std::vector<double>& gx, const std::vector<double>& gy, double pitch,
                     std::vector<double>& h) const;

    int nx() const { return nx_; }
    int ny() const { return ny_; }

  private:
    int nx_, ny_;
    struct Plans;
    std::unique_ptr<Plans> plans_;
};

// The same least-squares problem solved with Eigen's sparse LDL^T (one height
// pinned, then mean removed): the reference the DCT solver is tested against.
double integrateGradientsSparse(int nx, int ny, const std::vector<double>& gx, const std::vector<double>& gy,
                                double pitch, std::vector<double>& h);

// The RMS over all edges of (h_q - h_p) / pitch - (g_p + g_q) / 2.
double gradientResidual(int nx, int ny, const std::vector<double>& gx, const std::vector<double>& gy, double pitch,
                        const std::vector<double>& h);

}  // namespace caustic
