#include "caustic/core/decomposition/point_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace caustic {

PointGrid::PointGrid(std::span<const Eigen::Vector2d> points, double per_cell) : points_(points.begin(), points.end()) {
    if (points_.empty()) {
        start_.assign(2, 0);
        return;
    }
    Eigen::Vector2d lo = points_[0], hi = points_[0];
    for (const auto& p : points_) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    const Eigen::Vector2d extent = (hi - lo).cwiseMax(1e-12);
    const double cells = std::max(1.0, static_cast<double>(points_.size()) / per_cell);
    cell_ = std::sqrt(extent.x() * extent.y() / cells);
    // A degenerate (line-like) set: size cells along the long side.
    cell_ = std::max(cell_, std::max(extent.x(), extent.y()) / cells);
    nx_ = std::clamp(static_cast<int>(extent.x() / cell_) + 1, 1, 1 << 14);
    ny_ = std::clamp(static_cast<int>(extent.y() / cell_) + 1, 1, 1 << 14);
    lo_ = lo;

    std::vector<int> cell_of(points_.size());
    start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
    for (std::size_t i = 0; i < points_.size(); ++i) {
        const int cx = std::clamp(static_cast<int>((points_[i].x() - lo_.x()) / cell_), 0, nx_ - 1);
        const int cy = std::clamp(static_cast<int>((points_[i].y() - lo_.y()) / cell_), 0, ny_ - 1);
        cell_of[i] = cy * nx_ + cx;
        ++start_[cell_of[i] + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    order_.resize(points_.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < points_.size(); ++i) order_[fill[cell_of[i]]++] = static_cast<int>(i);
}

void PointGrid::collect(const Eigen::Vector2d& q, int k, int exclude,
                        std::vector<std::pair<double, int>>& found) const {
    found.clear();
    if (points_.empty() || k <= 0) return;
    const int cx = std::clamp(static_cast<int>(std::floor((q.x() - lo_.x()) / cell_)), 0, nx_ - 1);
    const int cy = std::clamp(static_cast<int>(std::floor((q.y() - lo_.y()) / cell_)), 0, ny_ - 1);
    const int max_ring = std::max({cx, nx_ - 1 - cx, cy, ny_ - 1 - cy});
    auto visit = [&](int x, int y) {
        if (x < 0 || y < 0 || x >= nx_ || y >= ny_) return;
        const int c = y * nx_ + x;
        for (int j = start_[c]; j < start_[c + 1]; ++j) {
            const int i = order_[j];
            if (i == exclude) continue;
            found.emplace_back((points_[i] - q).squaredNorm(), i);
        }
    };
    for (int ring = 0; ring <= max_ring; ++ring) {
        if (ring == 0) {
            visit(cx, cy);
        } else {
            for (int x = cx - ring; x <= cx + ring; ++x) {
                visit(x, cy - ring);
                visit(x, cy + ring);
            }
            for (int y = cy - ring + 1; y <= cy + ring - 1; ++y) {
                visit(cx - ring, y);
                visit(cx + ring, y);
            }
        }
        // Points in rings not yet visited are at least ring * cell_ away from q
        // (q lies in, or beyond the grid's edge next to, the centre cell).
        if (static_cast<int>(found.size()) >= k) {
            std::nth_element(found.begin(), found.begin() + (k - 1), found.end());
            const double reach = ring * cell_;
            if (found[k - 1].first <= reach * reach) break;
        }
    }
    if (static_cast<int>(found.size()) >= k) std::nth_element(found.begin(), found.begin() + (k - 1), found.end());
}

std::vector<int> PointGrid::kNearest(const Eigen::Vector2d& q, int k, int exclude) const {
    std::vector<std::pair<double, int>> found;
    collect(q, k, exclude, found);
    const int count = std::min<int>(k, static_cast<int>(found.size()));
    std::partial_sort(found.begin(), found.begin() + count, found.end());
    std::vector<int> out(count);
    for (int i = 0; i < count; ++i) out[i] = found[i].second;
    return out;
}

double PointGrid::kthDistance(const Eigen::Vector2d& q, int k) const {
    std::vector<std::pair<double, int>> found;
    collect(q, k, -1, found);
    if (static_cast<int>(found.size()) < k) return std::numeric_limits<double>::infinity();
    return std::sqrt(found[k - 1].first);
}

}  // namespace caustic
