// Time to design one micropatch (docs/optics.md §4), printed as Markdown.
//
//   bench_micropatch
//
// The docs/optics.md prototype: 140 x 140 facets, a = 2.8 mm, D = 250 mm, ior 1.49,
// mu = (5, -3) mm, Sigma = [[1.44, 0.3], [0.3, 0.36]] mm^2. Open loop (the
// paper's design: mapping, normals, integration, two re-aims) and with the
// default moment correction (a trace, then a second design); also the gradient
// integration alone. Median of 21 runs after one warm-up.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "caustic/core/lens/gradient_integration.h"
#include "caustic/core/lens/micropatch.h"

using namespace caustic;

namespace {

template <class F>
double medianMs(F&& f, int runs = 21) {
    f();
    std::vector<double> t;
    for (int k = 0; k < runs; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        f();
        t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

}  // namespace

int main() {
    Gaussian kernel;
    kernel.weight = 1.0;
    kernel.mean_mm = Eigen::Vector2d(5.0, -3.0);
    kernel.cov_mm2 << 1.44, 0.3, 0.3, 0.36;
    MicropatchOptions open_loop;
    open_loop.moment_corrections = 0;
    const MicropatchOptions corrected;  // defaults: one correction
    MicropatchOptions twice;
    twice.moment_corrections = 2;
    MicropatchOptions point = corrected;
    point.light.point = true;
    point.light.position_mm = Eigen::Vector3d(150.0, -80.0, 2000.0);

    const GradientIntegrator shared(140, 140);
    std::vector<double> gx(140 * 140, 0.01), gy(140 * 140, -0.02), h;
    for (int k = 0; k < 140 * 140; ++k) gx[k] += 1e-4 * (k % 140), gy[k] += 1e-4 * (k / 140);

    std::printf("| step (140 x 140 facets) | ms |\n|---|---|\n");
    std::printf("| DCT plan for a 140 x 140 grid (once per facet count) | %.2f |\n",
                medianMs([] { GradientIntegrator g(140, 140); }));
    std::printf("| one least-squares integration (DCT) | %.2f |\n",
                medianMs([&] { shared.integrate(gx, gy, 0.02, h); }));
    std::printf("| one least-squares integration (Eigen sparse LDL^T, the reference) | %.2f |\n",
                medianMs([&] { integrateGradientsSparse(140, 140, gx, gy, 0.02, h); }, 5));
    std::printf("| patch, open loop, shared plan | %.2f |\n",
                medianMs([&] { designMicropatch(kernel, Eigen::Vector2d::Zero(), open_loop, &shared); }));
    std::printf("| patch, open loop, own plan | %.2f |\n",
                medianMs([&] { designMicropatch(kernel, Eigen::Vector2d::Zero(), open_loop); }));
    std::printf("| patch, 1 moment correction (default), shared plan | %.2f |\n",
                medianMs([&] { designMicropatch(kernel, Eigen::Vector2d::Zero(), corrected, &shared); }));
    std::printf("| patch, 2 moment corrections, shared plan | %.2f |\n",
                medianMs([&] { designMicropatch(kernel, Eigen::Vector2d::Zero(), twice, &shared); }));
    std::printf("| patch, 1 moment correction, point light at 2 m | %.2f |\n",
                medianMs([&] { designMicropatch(kernel, Eigen::Vector2d::Zero(), point, &shared); }));
    return 0;
}
