#pragma once
// Job files (TOML, configs/jobs/): the settings of a run, with units in comments.

#include <filesystem>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/lens/lens_assembly.h"
#include "caustic/core/simulation/photon_tracer.h"

namespace caustic::pipeline {

// The [mill] and [dry_run] tables: what `caustic run` mills the lens with, and
// how finely its dry run on the simulated mill is sampled. Paths are taken from
// the job file's directory; empty: the built-in defaults (planner/machine.h,
// cutter.h, stock.h, which equal configs/machines/egx-600.toml,
// configs/tools/c2-171-010k.toml and configs/stock/pmma-100x100x10.toml).
struct MillJob {
    std::filesystem::path machine;            // [mill] machine: a machine file
    std::filesystem::path tool;               // [mill] tool: a tool file
    std::filesystem::path stock;              // [mill] stock: a stock file
    std::filesystem::path rough_tool;         // [mill] rough_tool: an end mill file that roughs first; empty: none
    std::string axis = "x";                   // [mill] axis: raster lines along "x" or "y"
    bool one_way = false;                     // [mill] one_way: every line cut in the same direction
    double tolerance_mm = 0.005;              // [mill] tolerance_mm: one-sided simplification of the draft (mm)
    bool lattice = true;                      // [mill] lattice: the fine pass on the machine's lattice (plan.h)
    double band_above_um = 2.0;               // [mill] band_above_um: how far above the compensated path (um)
    double band_below_um = 1.0;               // [mill] band_below_um: how far below it (um)
    double margin_mm = 1.0;                   // [mill] margin_mm: moat cleared around the part (mm)
    std::optional<double> draft_stepover_mm;  // [mill] draft_stepover_mm: overrides the tool file's (mm)
    std::optional<double> fine_stepover_mm;   // [mill] fine_stepover_mm: overrides the tool file's (mm)
    double dry_run_pixel_mm = 0.05;           // [dry_run] pixel_mm: the as-milled heightmap's pitch (mm)
    double face_pixel_mm = 0.01;              // [dry_run] face_pixel_mm: the traced as-milled face's pitch (mm)
};

// Everything a job file can set for `caustic design` (and `run`).
struct DesignJob {
    DecomposeOptions decompose;
    AssemblyOptions assembly;
    std::filesystem::path material;  // [lens] material: a material file; empty: assembly.optics.ior as given
    double lens_width_mm = 0.0;      // [lens] width_mm: 0, or cols * patch_mm (a check)
    std::int64_t simulate_photons = 32'000'000;  // [simulate] photons traced for caustic.png
    std::uint64_t simulate_seed = 1;
    SurfaceNormals simulate_normals = SurfaceNormals::smooth;
    // [simulate] wave_*: `caustic run`'s wave-optics check of a sample of patches of
    // the as-milled face, each swept at wave_face_pixel_mm with the machine's Z steps.
    int wave_patches = 4;                                       // patches checked (count; 0: no check)
    std::vector<double> wave_wavelengths_nm = {450, 550, 650};  // white light, equal power each (nm)
    double wave_face_pixel_mm = 0.001;                          // the windows' face pitch (mm)
    double mesh_grid_mm = 0.1;                                  // [mesh] grid_mm: the mesh's sample pitch
    std::string mesh_format = "stl";                            // [mesh] format: stl, obj or ply
    // [light] source_deg, or source_size_mm + source_distance_mm (a lamp, a
    // projector): the light source's angular diameter (degrees), under which
    // `caustic run` traces the designed and as-milled walls a second time. The
    // design itself and the collimated pictures stay a point source's.
    double source_deg = kSunSourceDeg;
    MillJob mill;  // [mill], [dry_run]: used by `caustic run` only
};

// Reads every table of a job file over `job` (keys present replace the values
// given, keys absent leave them) and checks the whole: one InputError naming
// the file and the key for a syntax error, an unknown table or key, a value of
// the wrong type, or values that cannot make a lens (rows x cols != gaussians,
// a patch larger than the lens, D <= 0, an index <= 1 for a lens, ...). A
// relative material path is taken from the job file's directory.
void readJobFile(const std::filesystem::path& path, DesignJob& job);

// Checks a job however it was put together (job file and flags).
void validate(const DesignJob& job, const std::string& where);

// The job a design (or a run) runs: the defaults, then the job file if any,
// then `mode` if given (patches or global), then the material file's index; checked.
DesignJob loadDesignJob(const std::optional<std::filesystem::path>& file, const std::optional<std::string>& mode = {});

// Reads the [target] and [decompose] tables of a job file over `options`:
// keys present replace the values given, keys absent leave them. Throws
// InputError naming the file for a syntax error, an unknown key (a typo must not
// pass silently), or a value of the wrong type or out of range.
void applyJobFile(const std::filesystem::path& path, DecomposeOptions& options);

}  // namespace caustic::pipeline
