// The EM's candidate search: our uniform grid of kernel bounding boxes against a
// CGAL kd-tree over the kernel means (docs/optics.md §3 asks which is faster).
//
//   bench_em_index [IMAGE]
//
// Kernels come from a real decomposition (n = 4 M, 20 EM iterations) at
// m = 1024 and m = 4096. For every sample, each index yields candidate kernels;
// each candidate gets the single-precision Mahalanobis test of the EM. Both
// must find the same kernels within the cut-off (checked: the counts agree).
// One thread, so the index is what is measured.
#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Kd_tree.h>
#include <CGAL/Search_traits_2.h>
#include <CGAL/Search_traits_adapter.h>
#include <CGAL/Simple_cartesian.h>
#include <omp.h>

#include <Eigen/LU>

#include <boost/function_output_iterator.hpp>
#include <chrono>
#include <cstdio>
#include <string>

#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/decomposition/kernel_grid.h"
#include "caustic/core/decomposition/sampling.h"
#include "caustic/core/io/image_io.h"

using namespace caustic;

namespace {

using K = CGAL::Simple_cartesian<double>;
using Point = K::Point_2;
using Indexed = boost::tuple<Point, int>;
using Traits =
    CGAL::Search_traits_adapter<Indexed, CGAL::Nth_of_tuple_property_map<0, Indexed>, CGAL::Search_traits_2<K>>;
using Tree = CGAL::Kd_tree<Traits>;
using Circle = CGAL::Fuzzy_sphere<Traits>;

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

struct Terms {
    float mx, my, ia, ib2, ic;
};

bool inside(const Terms& t, float x, float y, float c2) {
    const float dx = x - t.mx, dy = y - t.my;
    return t.ia * dx * dx + t.ib2 * dx * dy + t.ic * dy * dy < c2;
}

// What the tree reports goes straight to the test (an assignable functor: CGAL
// copies its output iterator).
struct Visit {
    const std::vector<Terms>* terms;
    float x, y, c2;
    std::int64_t* candidates;
    std::int64_t* active;
    void operator()(const Indexed& q) const {
        ++*candidates;
        *active += inside((*terms)[boost::get<1>(q)], x, y, c2);
    }
};

}  // namespace

int main(int argc, char** argv) {
    const std::string image = argc > 1 ? argv[1] : "examples/camera.png";
    omp_set_num_threads(1);
    const Target target = makeTarget(loadLuminance(image), 89.6);
    const double cutoff = 4.0;
    const float c2 = static_cast<float>(cutoff * cutoff);
    std::printf(
        "| m | index | build s | search s / 4M samples | ns / sample | candidates / sample | within cut-off / sample "
        "|\n");
    std::printf("|---|---|---|---|---|---|---|\n");
    for (int m : {1024, 4096}) {
        DecomposeOptions o;
        o.gaussians = m;
        o.iterations = 20;
        omp_set_num_threads(2);
        const Decomposition d = decompose(target, o);
        omp_set_num_threads(1);
        const std::vector<Gaussian>& kernels = d.mixture.gaussians;
        const std::vector<Eigen::Vector2f> samples = sampleTarget(target, o.samples, 77);
        Eigen::Vector2d lo = samples[0].cast<double>(), hi = lo;
        for (const auto& p : samples) {
            lo = lo.cwiseMin(p.cast<double>());
            hi = hi.cwiseMax(p.cast<double>());
        }
        std::vector<Terms> terms(m);
        double max_reach = 0.0;
        for (int j = 0; j < m; ++j) {
            const Eigen::Matrix2d inv = kernels[j].cov_mm2.inverse();
            terms[j] = {float(kernels[j].mean_mm.x()), float(kernels[j].mean_mm.y()), float(inv(0, 0)),
                        float(2.0 * inv(0, 1)), float(inv(1, 1))};
            max_reach = std::max(max_reach, cutoff * std::sqrt(eigenSymmetric2(kernels[j].cov_mm2).lambda_max));
        }

        // Grid.
        double t0 = now();
        const KernelGrid grid = buildKernelGrid(kernels, lo, hi, cutoff, 0.25);
        const double grid_build = now() - t0;
        std::int64_t grid_candidates = 0, grid_active = 0;
        t0 = now();
        for (const auto& p : samples) {
            const std::size_t c = grid.cellOf(p.x(), p.y());
            for (int e = grid.start[c]; e < grid.start[c + 1]; ++e) {
                ++grid_candidates;
                grid_active += inside(terms[grid.kernel[e]], p.x(), p.y(), c2);
            }
        }
        const double grid_search = now() - t0;

        // kd-tree over the means, queried with the largest reach of any kernel.
        t0 = now();
        std::vector<Indexed> points;
        for (int j = 0; j < m; ++j) points.emplace_back(Point(kernels[j].mean_mm.x(), kernels[j].mean_mm.y()), j);
        Tree tree(points.begin(), points.end());
        tree.build();
        const double tree_build = now() - t0;
        std::int64_t tree_candidates = 0, tree_active = 0;
        t0 = now();
        for (const auto& p : samples) {
            const float x = p.x(), y = p.y();
            tree.search(boost::make_function_output_iterator(Visit{&terms, x, y, c2, &tree_candidates, &tree_active}),
                        Circle(Point(x, y), max_reach, 0.0));
        }
        const double tree_search = now() - t0;

        const double n = double(samples.size());
        std::printf("| %d | uniform grid (ours) | %.4f | %.3f | %.1f | %.1f | %.2f |\n", m, grid_build, grid_search,
                    1e9 * grid_search / n, grid_candidates / n, grid_active / n);
        std::printf("| %d | CGAL kd-tree, radius %.2f mm | %.4f | %.3f | %.1f | %.1f | %.2f |\n", m, max_reach,
                    tree_build, tree_search, 1e9 * tree_search / n, tree_candidates / n, tree_active / n);
        if (grid_active != tree_active)
            std::printf("\nMISMATCH: grid found %lld kernels within the cut-off, the tree %lld\n",
                        (long long)grid_active, (long long)tree_active);
        std::fflush(stdout);
    }
    return 0;
}
