#pragma once
// From a Gaussian mixture to a whole lens (docs/optics.md §5; the paper's section
// 6): a grid of cells, the linear assignment of kernels to cells, annealing,
// proxy heights, then one micropatch per cell, sampled into one Surface.

#include <cstdint>
#include <string>
#include <vector>

#include "caustic/core/decomposition/gaussian_mixture.h"
#include "caustic/core/lens/annealing.h"
#include "caustic/core/lens/assignment.h"
#include "caustic/core/lens/micropatch.h"
#include "caustic/core/lens/patch_grid.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/util/progress.h"

namespace caustic {

// How the patches become one surface.
enum class AssemblyMode {
    // Each micropatch is offset to its proxy's height and placed as it is:
    // every kernel keeps its designed shape; small steps remain at patch borders.
    patches,
    // The slopes of all placed patches integrated in one least-squares solve
    // over the whole lens: a continuous surface, at some cost to each kernel's shape.
    global,
};
const char* toString(AssemblyMode mode);
AssemblyMode parseAssemblyMode(const std::string& name);  // throws InputError

struct AssemblyOptions {
    double patch_mm = 2.8;           // a: side of a micropatch (mm)
    int rows = 0, cols = 0;          // the grid; 0, 0: rows x cols = m shaped to the target's aspect
    double pixel_mm = 0.02;          // surface sample pitch (mm); must divide patch_mm
    double base_thickness_mm = 3.0;  // the thinnest glass of the lens (mm)
    LensOptics optics;               // distance, glass, mirror or lens, light
    AssignmentOptions assignment;    // the linear assignment that starts the annealing
    AnnealOptions anneal;            // the annealing
    int height_rounds = 3;           // rounds of proxy heights and re-aiming
    AssemblyMode mode = AssemblyMode::patches;
    // Patches mode: offset the placed patches so that neighbours meet across
    // their borders in least squares (instead of each at its proxy's mean height).
    bool level_patches = true;
    // Micropatch design (MicropatchOptions has the meaning of each).
    double truncation_sigmas = 3.0;
    PatchMap patch_map =
        PatchMap::separable;  // smooth: SSIM 0.93 against 0.78 for the paper's concentric map (bench/RESULTS.md)
    int patch_refinements = 2;
    int moment_corrections = 1;
    std::int64_t correction_photons = 100'000;
};

// Throws InputError (one line naming the value) for options that cannot make
// a lens: a patch or pixel <= 0, a pixel that does not divide the patch, a
// base < 0, D <= 0, an index <= 1 for a lens, rounds < 0, a point light
// not above the lens.
void validate(const AssemblyOptions& options);

// Samples per patch side: patch / pixel, which must be a whole number >= 2
// (InputError otherwise).
int facetsPerPatch(const AssemblyOptions& options);

// The micropatch design these options ask for (size, facets, optics, map,
// refinements, corrections), on the lens's base thickness.
MicropatchOptions micropatchOptions(const AssemblyOptions& options);

// The surface of a lens of m kernels is m patches of (patch / pixel)^2 samples.
// More than this (the paper's lens has 25 M, and the assembly holds a few maps
// of its size) is refused before anything is allocated: a pixel of 0.001 mm
// would otherwise run out of memory slowly.
inline constexpr std::int64_t kMaxSurfaceSamples = 100'000'000;
// Throws InputError naming the sample count, the pixel and the patch.
void validateSurfaceSize(const AssemblyOptions& options, std::int64_t kernels);

struct ProxyHeights {
    std::vector<double> thickness_mm;        // T at each cell's centre
    std::vector<Eigen::Vector2d> gradients;  // each proxy's slope, aimed from that thickness
    std::vector<double> residual_rms;        // per round: RMS slope mismatch at the edge midpoints
};

// Proxy heights by least squares, so that neighbouring proxy planes meet at
// the midpoints of their shared edges (the integration of the proxies' slopes
// on the cell grid), with re-aiming from each new height, `rounds` times;
// offset so that no proxy corner is thinner than `base_thickness_mm`.
ProxyHeights optimiseHeights(const PatchGrid& grid, const std::vector<Eigen::Vector2d>& kernel_means,
                             const std::vector<int>& kernel_of_cell, const LensOptics& optics, double base_thickness_mm,
                             int rounds);

struct AssemblyTimings {
    double assignment_s = 0.0, anneal_s = 0.0, heights_s = 0.0, patches_s = 0.0, integrate_s = 0.0, total_s = 0.0;
};

struct Assembly {
    Surface surface;  // the lens, optics frame, footprint = the grid
    PatchGrid grid;
    std::vector<int> kernel_of_cell;   // after annealing
    double assignment_cost_mm2 = 0.0;  // sum |x_c - mu|^2 of the linear assignment
    AnnealResult anneal;
    ProxyHeights heights;
    double max_patch_residual = 0.0;     // largest micropatch integration residual (slope)
    double global_residual = 0.0;        // global mode: RMS slope residual of the whole-lens solve
    double border_step_before_mm = 0.0;  // patches mode: RMS step across patch borders at the proxies' heights...
    double border_step_mm = 0.0;         // ... and after levelling (beyond what the edge slopes predict)
    double depth_range_mm = 0.0;         // max T - min T over the surface
    double steepest_slope = 0.0;         // largest |grad T| between neighbouring samples
    AssemblyTimings timings;
};

// The whole assembly of `mixture` (whose target rectangle [0, W] x [0, H]
// the lens is centred on). `progress` may be empty.
Assembly assembleLens(const GaussianMixture& mixture, const AssemblyOptions& options, const Progress& progress = {});

}  // namespace caustic
