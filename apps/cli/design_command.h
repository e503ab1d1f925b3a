#pragma once
// `caustic design IMAGE -o OUTDIR [--job X.toml]`: the whole lens. Decompose
// the picture, assemble the micropatches, trace the result, and write
// mixture.json, surface.pfm (+ .json, .png), surface.stl, caustic.png (+ .pfm),
// metrics.json and anneal.json into OUTDIR.

#include <filesystem>
#include <optional>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/lens/lens_assembly.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/lens/target.h"
#include "cli/job_config.h"

namespace caustic::cli {

struct DesignCommand {
    std::filesystem::path image;
    std::filesystem::path output_dir;
    std::optional<std::filesystem::path> job;
    std::optional<std::string> mode;  // overrides lens.mode: patches or global
    std::optional<std::filesystem::path> mixture;  // reuse a decomposition (mixture.json) instead of decomposing
};

void addDesignCommand(CLI::App& app, DesignCommand& command, bool& selected);

// The job a design runs: defaults, then the job file, then the flags; checked.
DesignJob designJob(const DesignCommand& command);

// Runs it; `show_progress` draws a bar on a terminal.
void runDesign(const DesignCommand& command, bool show_progress);

// What a design computed, beside the files it wrote (for `caustic run`).
struct DesignResult {
    DesignJob job;
    Target target;               // the picture on the wall
    Decomposition decomposition; // the mixture and its EM log (em: per iteration)
    Assembly assembly;           // the surface, the annealing's energy per sweep
    TraceOptions trace_options;  // how the caustic was traced (the target's wall grid)
    TraceResult trace;           // the simulated caustic of the ideal surface
    Image render;                // the mixture's light on the target's grid
    nlohmann::json metrics;      // metrics.json
};

// runDesign's work: everything computed, then written into command.output_dir.
DesignResult designLens(const DesignCommand& command, bool show_progress);

}  // namespace caustic::cli
