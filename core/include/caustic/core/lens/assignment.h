#pragma once
// Linear assignment: which kernel goes to which cell, minimising the total
// squared distance between cell centres and kernel means (docs/optics.md §5, the
// start of the annealing).

#include <Eigen/Core>
#include <vector>

namespace caustic {

// The exact minimum-cost perfect matching of an n x n dense cost matrix
// (row-major, cost[r * n + c]): the shortest-augmenting-path Hungarian method
// with potentials, O(n^3). Returns column_of_row.
std::vector<int> solveAssignment(int n, const std::vector<double>& cost);

struct AssignmentOptions {
    // Up to this many cells the assignment is solved exactly in one piece;
    // above, the cells and kernels are split recursively in matching halves
    // (a k-d split) into blocks of at most this many, each solved exactly.
    int exact_max = 1024;
};

// kernel_of_cell for cells on a rows x cols grid (cell c = row * cols + col,
// centres given) and kernel means, both in mm. Requires as many kernels as cells.
std::vector<int> assignKernels(const std::vector<Eigen::Vector2d>& cell_centres, int rows, int cols,
                               const std::vector<Eigen::Vector2d>& kernel_means, const AssignmentOptions& options = {});

// Sum over cells of |centre - mean of its kernel|^2 (mm^2).
double assignmentCost(const std::vector<Eigen::Vector2d>& cell_centres,
                      const std::vector<Eigen::Vector2d>& kernel_means, const std::vector<int>& kernel_of_cell);

}  // namespace caustic
