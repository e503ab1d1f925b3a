#pragma once
// Capacity-constrained Voronoi tessellation (Balzer, Schlömer and Deussen 2009):
// sites that each own the same number of points, placed at their centroids.
// It gives the EM its starting kernels (docs/optics.md §2).

#include <Eigen/Core>
#include <functional>
#include <span>
#include <vector>

namespace caustic {

struct CcvtOptions {
    int max_iterations = 200;  // sweeps over neighbouring pairs; each ends by moving sites to centroids
    int neighbours = 8;        // each site is paired with its k nearest sites (m - 1: every pair)
};

struct Ccvt {
    std::vector<Eigen::Vector2d> sites;  // centroid of each site's points
    std::vector<int> owner;              // site of each point
    std::vector<int> capacity;           // points per site: floor(n/m) or ceil(n/m), fixed
    std::vector<double> energy;          // sum of squared distances to the owner, after each sweep (mm^2)
    std::vector<std::int64_t> swaps;     // swaps made in each sweep
    int iterations = 0;
    bool converged = false;  // a full sweep found no swap to make
};

// `progress(fraction)` is called after each sweep, may be empty.
// Throws InputError if m < 1 or m exceeds the number of points.
Ccvt computeCcvt(std::span<const Eigen::Vector2f> points, int m, const CcvtOptions& options = {},
                 const std::function<void(double)>& progress = {});

// For each site, the radius of the query around it that holds its k nearest
// points (k = that site's capacity): the initial kernel sigma of the paper (§4.1).
std::vector<double> knnRadii(std::span<const Eigen::Vector2f> points, const Ccvt& ccvt);

}  // namespace caustic
