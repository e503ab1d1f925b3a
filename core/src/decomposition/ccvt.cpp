#include "caustic/core/decomposition/ccvt.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <string>

#include "caustic/core/decomposition/point_grid.h"
#include "caustic/core/util/error.h"

namespace caustic {
namespace {

// Position along a Hilbert curve on a 2^16 x 2^16 grid.
std::uint64_t hilbertIndex(std::uint32_t x, std::uint32_t y) {
    constexpr std::uint32_t n = 1u << 16;
    std::uint64_t d = 0;
    for (std::uint32_t s = n / 2; s > 0; s /= 2) {
        const std::uint32_t rx = (x & s) ? 1 : 0;
        const std::uint32_t ry = (y & s) ? 1 : 0;
        d += static_cast<std::uint64_t>(s) * s * ((3 * rx) ^ ry);
        if (ry == 0) {
            if (rx == 1) {
                x = n - 1 - x;
                y = n - 1 - y;
            }
            std::swap(x, y);
        }
    }
    return d;
}

struct Candidate {
    double gain;  // how much closer the point is to the other site
    int slot;     // index into the owner's member list
};

class CcvtSolver {
  public:
    CcvtSolver(std::span<const Eigen::Vector2f> points, int m) : points_(points), m_(m) {
        const auto n = static_cast<int>(points.size());
        result_.capacity.assign(m, n / m);
        for (int i = 0; i < n % m; ++i) ++result_.capacity[i];
        initialAssignment();
    }

    Ccvt run(const CcvtOptions& options, const std::function<void(double)>& progress) {
        std::vector<char> moved(m_, 1), changed(m_, 0);
        bool full = true;
        for (int iter = 0; iter < options.max_iterations; ++iter) {
            const auto pairs = neighbourPairs(options.neighbours);
            std::fill(changed.begin(), changed.end(), 0);
            std::int64_t swaps = 0;
            for (const auto& [i, j] : pairs) {
                // A pair whose sites and members are as they were when it was last
                // tested cannot swap now; a full sweep re-tests everything.
                if (!full && !moved[i] && !moved[j] && !changed[i] && !changed[j]) continue;
                const int s = swapPair(i, j);
                if (s > 0) {
                    swaps += s;
                    changed[i] = changed[j] = 1;
                }
            }
            for (int i = 0; i < m_; ++i)
                if (changed[i]) result_.sites[i] = centroid(i);
            moved = changed;
            result_.swaps.push_back(swaps);
            result_.energy.push_back(energy());
            result_.iterations = iter + 1;
            if (progress) progress(static_cast<double>(iter + 1) / options.max_iterations);
            if (swaps == 0) {
                if (full) {
                    result_.converged = true;
                    break;
                }
                full = true;  // confirm with a sweep over every pair
            } else {
                full = false;
            }
        }
        result_.owner.assign(points_.size(), -1);
        for (int i = 0; i < m_; ++i)
            for (int p : members_[i]) result_.owner[p] = i;
        return std::move(result_);
    }

  private:
    void initialAssignment() {
        // Consecutive runs along a Hilbert curve are compact: a good start.
        Eigen::Vector2f lo = points_[0], hi = points_[0];
        for (const auto& p : points_) {
            lo = lo.cwiseMin(p);
            hi = hi.cwiseMax(p);
        }
        const Eigen::Vector2f extent = (hi - lo).cwiseMax(1e-12f);
        const float scale = 65535.0f / std::max(extent.x(), extent.y());
        std::vector<std::pair<std::uint64_t, int>> keyed(points_.size());
        for (std::size_t i = 0; i < points_.size(); ++i) {
            const Eigen::Vector2f g = (points_[i] - lo) * scale;
            keyed[i] = {hilbertIndex(static_cast<std::uint32_t>(g.x()), static_cast<std::uint32_t>(g.y())),
                        static_cast<int>(i)};
        }
        std::sort(keyed.begin(), keyed.end());
        members_.assign(m_, {});
        result_.sites.assign(m_, Eigen::Vector2d::Zero());
        std::size_t next = 0;
        for (int i = 0; i < m_; ++i) {
            members_[i].reserve(result_.capacity[i]);
            for (int k = 0; k < result_.capacity[i]; ++k) members_[i].push_back(keyed[next++].second);
            result_.sites[i] = centroid(i);
        }
    }

    Eigen::Vector2d centroid(int i) const {
        Eigen::Vector2d c = Eigen::Vector2d::Zero();
        for (int p : members_[i]) c += points_[p].cast<double>();
        return c / static_cast<double>(members_[i].size());
    }

    double energy() const {
        double e = 0.0;
        for (int i = 0; i < m_; ++i)
            for (int p : members_[i]) e += (points_[p].cast<double>() - result_.sites[i]).squaredNorm();
        return e;
    }

    std::vector<std::pair<int, int>> neighbourPairs(int k) const {
        k = std::clamp(k, 1, std::max(1, m_ - 1));
        std::vector<std::pair<int, int>> pairs;
        if (m_ < 2) return pairs;
        const PointGrid grid(result_.sites, 2.0);
        pairs.reserve(static_cast<std::size_t>(m_) * k);
        for (int i = 0; i < m_; ++i)
            for (int j : grid.kNearest(result_.sites[i], k, i)) pairs.emplace_back(std::min(i, j), std::max(i, j));
        std::sort(pairs.begin(), pairs.end());
        pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
        return pairs;
    }

    // Balzer's swap: sort each site's points by how much they would gain by
    // moving to the other site, and exchange pairs while the exchange lowers the
    // energy. Capacities are untouched.
    int swapPair(int i, int j) {
        const Eigen::Vector2d si = result_.sites[i], sj = result_.sites[j];
        auto gains = [&](int a, const Eigen::Vector2d& own, const Eigen::Vector2d& other, std::vector<Candidate>& out) {
            out.clear();
            double best = -std::numeric_limits<double>::infinity();
            for (int slot = 0; slot < static_cast<int>(members_[a].size()); ++slot) {
                const Eigen::Vector2d x = points_[members_[a][slot]].cast<double>();
                const double g = (x - own).squaredNorm() - (x - other).squaredNorm();
                out.push_back({g, slot});
                best = std::max(best, g);
            }
            return best;
        };
        const double best_i = gains(i, si, sj, gi_);
        const double best_j = gains(j, sj, si, gj_);
        if (!(best_i + best_j > 0.0)) return 0;
        auto by_gain = [](const Candidate& a, const Candidate& b) { return a.gain > b.gain; };
        std::sort(gi_.begin(), gi_.end(), by_gain);
        std::sort(gj_.begin(), gj_.end(), by_gain);
        const std::size_t limit = std::min(gi_.size(), gj_.size());
        int swaps = 0;
        for (std::size_t k = 0; k < limit && gi_[k].gain + gj_[k].gain > 0.0; ++k) {
            std::swap(members_[i][gi_[k].slot], members_[j][gj_[k].slot]);
            ++swaps;
        }
        return swaps;
    }

    std::span<const Eigen::Vector2f> points_;
    int m_;
    std::vector<std::vector<int>> members_;
    std::vector<Candidate> gi_, gj_;
    Ccvt result_;
};

}  // namespace

Ccvt computeCcvt(std::span<const Eigen::Vector2f> points, int m, const CcvtOptions& options,
                 const std::function<void(double)>& progress) {
    if (m < 1) throw InputError("number of sites must be at least 1, got " + std::to_string(m));
    if (static_cast<std::size_t>(m) > points.size())
        throw InputError("cannot place " + std::to_string(m) + " sites on " + std::to_string(points.size()) +
                         " points: need at least one point per site");
    CcvtSolver solver(points, m);
    return solver.run(options, progress);
}

std::vector<double> knnRadii(std::span<const Eigen::Vector2f> points, const Ccvt& ccvt) {
    std::vector<Eigen::Vector2d> pts(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) pts[i] = points[i].cast<double>();
    const PointGrid grid(pts, 8.0);
    std::vector<double> radii(ccvt.sites.size());
    for (std::size_t i = 0; i < ccvt.sites.size(); ++i) radii[i] = grid.kthDistance(ccvt.sites[i], ccvt.capacity[i]);
    return radii;
}

}  // namespace caustic
