#pragma once
// A uniform grid over a static set of 2-D points, for nearest-neighbour queries.

#include <Eigen/Core>
#include <span>
#include <vector>

namespace caustic {

class PointGrid {
  public:
    // `per_cell`: the average number of points a cell should hold.
    PointGrid(std::span<const Eigen::Vector2d> points, double per_cell = 4.0);

    // The k nearest points to q (by index into the original span), nearest first,
    // skipping index `exclude`. Returns fewer than k only if there are fewer points.
    std::vector<int> kNearest(const Eigen::Vector2d& q, int k, int exclude = -1) const;

    // Distance from q to its k-th nearest point (k >= 1); +infinity if there are
    // fewer than k points.
    double kthDistance(const Eigen::Vector2d& q, int k) const;

  private:
    // Squared distances and indices of the k nearest, unsorted beyond the k-th.
    void collect(const Eigen::Vector2d& q, int k, int exclude, std::vector<std::pair<double, int>>& found) const;

    std::vector<Eigen::Vector2d> points_;
    Eigen::Vector2d lo_ = Eigen::Vector2d::Zero();
    double cell_ = 1.0;
    int nx_ = 1, ny_ = 1;
    std::vector<int> start_;  // CSR: points of cell c are order_[start_[c] .. start_[c + 1])
    std::vector<int> order_;
};

}  // namespace caustic
