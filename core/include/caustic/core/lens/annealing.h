#pragma once
// Simulated annealing of the kernel-to-cell assignment (docs/optics.md §5; the
// paper's section 6.1, equation (6)): swap the kernels of two cells, keep the
// swap by the Metropolis rule, cool geometrically.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "caustic/core/lens/patch_grid.h"

namespace caustic {

struct AnnealOptions {
    int sweeps = 200;  // sweeps of m proposals each
    // The first temperature, in units of the start's mean energy per edge: a
    // swap that adds one mean edge's worth is kept with probability 1/e. The
    // start is already a good (linear-assignment) order; a temperature set by
    // the mean uphill swap would scramble it.
    double initial_temperature = 1.0;
    double final_temperature_ratio = 1e-4;  // last temperature / first (geometric cooling between)
    int swap_radius_cells = 3;              // a swap pairs cells at most this many cells apart along each axis
    double compatibility_weight = 1.0;      // weight of C, the slope mismatch along shared edges
    double smoothness_weight = 1.0;         // weight of S, the slope change across shared edges
    std::uint64_t seed = 1;                 // the same seed gives the same arrangement
};

// The energy E = (wC C + wS S) / m^2 of equation (6), for cell gradients
// g_c (dT/dx, dT/dy) on `grid`: over every shared edge of length a,
// C += a^2 (g_c,par - g_c',par)^2 (the slope along the edge) and
// S += a^2 (g_c,perp - g_c',perp)^2 (the slope across it).
double arrangementEnergy(const PatchGrid& grid, const std::vector<Eigen::Vector2d>& gradients,
                         const AnnealOptions& options = {});

struct AnnealResult {
    std::vector<int> kernel_of_cell;
    std::vector<double> energy;       // E before the first sweep, then after each sweep (sweeps + 1 entries)
    std::vector<double> temperature;  // the temperature of each sweep
    std::int64_t proposals = 0;
    std::int64_t accepted = 0;
    double seconds = 0.0;
};

// Anneals from `start` (kernel_of_cell). Each cell's proxy is designed at its
// thickness `cell_thickness_mm[c]` to its kernel's mean. Throws InputError if
// the start holds a cell whose kernel its proxy cannot reach; swaps into such
// a pairing are never accepted.
AnnealResult anneal(const PatchGrid& grid, const std::vector<Eigen::Vector2d>& kernel_means,
                    const std::vector<int>& start, const std::vector<double>& cell_thickness_mm,
                    const LensOptics& optics, const AnnealOptions& options = {});

}  // namespace caustic
