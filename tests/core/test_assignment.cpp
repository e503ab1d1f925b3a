#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "caustic/core/lens/assignment.h"
#include "caustic/core/util/rng.h"

using namespace caustic;

namespace {

double bruteForceMinimum(int n, const std::vector<double>& cost) {
    std::vector<int> p(n);
    std::iota(p.begin(), p.end(), 0);
    double best = 1e300;
    do {
        double c = 0.0;
        for (int r = 0; r < n; ++r) c += cost[r * n + p[r]];
        best = std::min(best, c);
    } while (std::next_permutation(p.begin(), p.end()));
    return best;
}

bool isPermutation(std::vector<int> v) {
    std::sort(v.begin(), v.end());
    for (std::size_t i = 0; i < v.size(); ++i)
        if (v[i] != static_cast<int>(i)) return false;
    return true;
}

}  // namespace

TEST(Assignment, HungarianEqualsBruteForce) {
    Rng rng(7);
    for (int trial = 0; trial < 60; ++trial) {
        const int n = 1 + trial % 7;
        std::vector<double> cost(n * n);
        for (double& c : cost) c = std::floor(rng.uniform() * 20.0);  // ties on purpose
        const std::vector<int> match = solveAssignment(n, cost);
        ASSERT_TRUE(isPermutation(match));
        double total = 0.0;
        for (int r = 0; r < n; ++r) total += cost[r * n + match[r]];
        EXPECT_DOUBLE_EQ(total, bruteForceMinimum(n, cost)) << "n = " << n << ", trial " << trial;
    }
}

TEST(Assignment, RecoversAShuffledGridExactlyAndBySplitting) {
    const int rows = 12, cols = 16;
    std::vector<Eigen::Vector2d> centres;
    for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c) centres.emplace_back(c + 0.5, r + 0.5);
    // Kernel k sits near cell perm[k]: the optimum puts every kernel home.
    std::vector<int> perm(centres.size());
    std::iota(perm.begin(), perm.end(), 0);
    Rng rng(3);
    for (std::size_t i = perm.size() - 1; i > 0; --i) std::swap(perm[i], perm[rng.below(i + 1)]);
    std::vector<Eigen::Vector2d> means(centres.size());
    for (std::size_t k = 0; k < perm.size(); ++k)
        means[k] = centres[perm[k]] + Eigen::Vector2d(0.2 * (rng.uniform() - 0.5), 0.2 * (rng.uniform() - 0.5));
    for (int exact_max : {1024, 16}) {
        const std::vector<int> kernel_of_cell = assignKernels(centres, rows, cols, means, {exact_max});
        ASSERT_TRUE(isPermutation(kernel_of_cell));
        for (std::size_t k = 0; k < perm.size(); ++k) EXPECT_EQ(kernel_of_cell[perm[k]], static_cast<int>(k));
    }
}

TEST(Assignment, SplittingStaysCloseToExactOnScatteredMeans) {
    const int rows = 16, cols = 16;
    std::vector<Eigen::Vector2d> centres, means;
    for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c) centres.emplace_back(c + 0.5, r + 0.5);
    Rng rng(11);
    for (std::size_t k = 0; k < centres.size(); ++k) means.emplace_back(rng.uniform() * cols, rng.uniform() * rows);
    const double exact = assignmentCost(centres, means, assignKernels(centres, rows, cols, means, {1024}));
    const double split = assignmentCost(centres, means, assignKernels(centres, rows, cols, means, {64}));
    EXPECT_GE(split, exact - 1e-9);
    EXPECT_LE(split, 1.25 * exact);
}
