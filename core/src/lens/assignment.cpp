#include "caustic/core/lens/assignment.h"

#include <algorithm>
#include <cassert>
#include <limits>
#include <numeric>

namespace caustic {

std::vector<int> solveAssignment(int n, const std::vector<double>& cost) {
    assert(n >= 0 && cost.size() == static_cast<std::size_t>(n) * n);
    if (n == 0) return {};
    // Rows are added one at a time; each addition is a Dijkstra search for the
    // cheapest augmenting path over reduced costs (u, v are the duals).
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> u(n + 1, 0.0), v(n + 1, 0.0), minv(n + 1);
    std::vector<int> row_of_col(n + 1, 0), way(n + 1, 0);  // 1-based; column 0 is the virtual start
    std::vector<char> used(n + 1);
    for (int r = 1; r <= n; ++r) {
        row_of_col[0] = r;
        int c0 = 0;
        std::fill(minv.begin(), minv.end(), inf);
        std::fill(used.begin(), used.end(), 0);
        do {
            used[c0] = 1;
            const int r0 = row_of_col[c0];
            const double* row = &cost[static_cast<std::size_t>(r0 - 1) * n];
            double delta = inf;
            int c1 = 0;
            for (int c = 1; c <= n; ++c) {
                if (used[c]) continue;
                const double reduced = row[c - 1] - u[r0] - v[c];
                if (reduced < minv[c]) {
                    minv[c] = reduced;
                    way[c] = c0;
                }
                if (minv[c] < delta) {
                    delta = minv[c];
                    c1 = c;
                }
            }
            for (int c = 0; c <= n; ++c) {
                if (used[c]) {
                    u[row_of_col[c]] += delta;
                    v[c] -= delta;
                } else {
                    minv[c] -= delta;
                }
            }
            c0 = c1;
        } while (row_of_col[c0] != 0);
        do {
            const int c1 = way[c0];
            row_of_col[c0] = row_of_col[c1];
            c0 = c1;
        } while (c0);
    }
    std::vector<int> col_of_row(n);
    for (int c = 1; c <= n; ++c) col_of_row[row_of_col[c] - 1] = c - 1;
    return col_of_row;
}

namespace {

struct Block {
    int row0, col0, rows, cols;
};

// Solves one block exactly: its cells against the given kernels.
void solveBlock(const std::vector<Eigen::Vector2d>& centres, int grid_cols, const Block& b,
                const std::vector<Eigen::Vector2d>& means, const std::vector<int>& kernels, std::vector<int>& out) {
    const int n = b.rows * b.cols;
    assert(static_cast<int>(kernels.size()) == n);
    std::vector<int> cells(n);
    for (int r = 0; r < b.rows; ++r)
        for (int c = 0; c < b.cols; ++c) cells[r * b.cols + c] = (b.row0 + r) * grid_cols + b.col0 + c;
    std::vector<double> cost(static_cast<std::size_t>(n) * n);
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k)
            cost[static_cast<std::size_t>(i) * n + k] = (centres[cells[i]] - means[kernels[k]]).squaredNorm();
    const std::vector<int> match = solveAssignment(n, cost);
    for (int i = 0; i < n; ++i) out[cells[i]] = kernels[match[i]];
}

// Splits the block and its kernels in matching halves along its longer side
// (kernels ordered by the same coordinate), until blocks are small enough.
void splitBlock(const std::vector<Eigen::Vector2d>& centres, int grid_cols, const Block& b,
                const std::vector<Eigen::Vector2d>& means, std::vector<int> kernels, int exact_max,
                std::vector<int>& out) {
    if (b.rows * b.cols <= exact_max || (b.rows == 1 && b.cols == 1)) {
        solveBlock(centres, grid_cols, b, means, kernels, out);
        return;
    }
    const bool split_cols = b.cols >= b.rows;
    const int axis = split_cols ? 0 : 1;
    Block lo = b, hi = b;
    if (split_cols) {
        lo.cols = b.cols / 2;
        hi.col0 = b.col0 + lo.cols;
        hi.cols = b.cols - lo.cols;
    } else {
        lo.rows = b.rows / 2;
        hi.row0 = b.row0 + lo.rows;
        hi.rows = b.rows - lo.rows;
    }
    const std::size_t n_lo = static_cast<std::size_t>(lo.rows) * lo.cols;
    std::nth_element(kernels.begin(), kernels.begin() + n_lo, kernels.end(), [&](int a, int c) {
        return means[a][axis] < means[c][axis] || (means[a][axis] == means[c][axis] && a < c);
    });
    std::vector<int> k_hi(kernels.begin() + n_lo, kernels.end());
    kernels.resize(n_lo);
    splitBlock(centres, grid_cols, lo, means, std::move(kernels), exact_max, out);
    splitBlock(centres, grid_cols, hi, means, std::move(k_hi), exact_max, out);
}

}  // namespace

std::vector<int> assignKernels(const std::vector<Eigen::Vector2d>& cell_centres, int rows, int cols,
                               const std::vector<Eigen::Vector2d>& kernel_means, const AssignmentOptions& options) {
    assert(rows > 0 && cols > 0);
    assert(cell_centres.size() == static_cast<std::size_t>(rows) * cols);
    assert(kernel_means.size() == cell_centres.size());
    std::vector<int> kernels(kernel_means.size());
    std::iota(kernels.begin(), kernels.end(), 0);
    std::vector<int> out(cell_centres.size(), -1);
    splitBlock(cell_centres, cols, Block{0, 0, rows, cols}, kernel_means, std::move(kernels),
               std::max(1, options.exact_max), out);
    return out;
}

double assignmentCost(const std::vector<Eigen::Vector2d>& cell_centres,
                      const std::vector<Eigen::Vector2d>& kernel_means, const std::vector<int>& kernel_of_cell) {
    double total = 0.0;
    for (std::size_t c = 0; c < cell_centres.size(); ++c)
        total += (cell_centres[c] - kernel_means[kernel_of_cell[c]]).squaredNorm();
    return total;
}

}  // namespace caustic
