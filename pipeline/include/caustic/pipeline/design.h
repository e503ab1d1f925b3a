#pragma once
// The design stage: a picture and a job -> the mixture, the surface, its
// simulated caustic and how close they come to the target (typed figures;
// metrics.json is built from them only when the files are written).

#include <filesystem>
#include <optional>

#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/io/mesh_export.h"
#include "caustic/core/lens/lens_assembly.h"
#include "caustic/core/lens/target.h"
#include "caustic/core/simulation/metrics.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/pipeline/config/job_config.h"
#include "caustic/pipeline/progress.h"

namespace caustic::pipeline {

// What to design: the picture someone facing the wall should see, and
// optionally a decomposition to reuse (mixture.json) instead of decomposing.
struct DesignInputs {
    std::filesystem::path image;
    std::optional<std::filesystem::path> mixture;
};

// How close each light comes to the other (docs/optics.md section 7).
struct DesignMetrics {
    ImageComparison mixture_vs_target{};
    double mixture_flux_inside_fraction = 0.0;  // of the mixture's unit flux, inside the target
    ImageComparison caustic_vs_target{};
    ImageComparison caustic_vs_mixture{};
    double caustic_flux_inside_fraction = 0.0;  // of all the light that left the lens
    double caustic_flux_reached_wall_fraction = 0.0;
    double total_internal_reflection_fraction = 0.0;
    std::int64_t photons = 0;  // traced for the caustic
};

struct DesignOutcome {
    DesignJob job;
    DesignInputs inputs;
    Target target;                // the picture on the wall
    Decomposition decomposition;  // the mixture and its EM log (em: per iteration)
    Assembly assembly;            // the surface, the annealing's energy per sweep
    TraceOptions trace_options;   // how the caustic was traced (the target's wall grid)
    TraceResult trace;            // the simulated caustic of the ideal surface
    Image render;                 // the mixture's light on the target's grid
    DesignMetrics metrics;
};

// Everything computed, nothing written. Throws InputError for a picture or a
// mixture that does not fit the job.
DesignOutcome design(const DesignJob& job, const DesignInputs& inputs, const ProgressSink& progress = {});

// Writes mixture.json, mixture-render.png, mixture-ellipses.png, surface.pfm
// (+ .json), caustic.png (+ .pfm), surface.<mesh format>, anneal.json and
// metrics.json into `dir` (created), each whole or not at all, and logs the
// figures. Returns the mesh's figures (metrics.json's "mesh").
MeshReport writeDesignFiles(const std::filesystem::path& dir, const DesignOutcome& outcome);

// A wall picture (linear) scaled to `reference`'s flux, display-encoded with its
// white and turned as someone facing the wall sees it, so pictures compare by eye.
Image wallDisplay(const Image& linear, const Image& reference, bool reflective);

}  // namespace caustic::pipeline
