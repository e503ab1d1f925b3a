#include "cli/design_command.h"

#include <spdlog/spdlog.h>

#include <cmath>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/util/error.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/io/mesh_export.h"
#include "caustic/core/simulation/metrics.h"
#include "caustic/core/io/mixture_io.h"
#include "caustic/core/decomposition/mixture_render.h"
#include "caustic/core/io/pfm.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/lens/surface.h"
#include "cli/material_config.h"
#include "cli/progress_bar.h"

namespace caustic::cli {
namespace {

nlohmann::json finiteOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

nlohmann::json comparisonJson(const ImageComparison& c) {
    return {{"psnr_db", finiteOrNull(c.psnr_db)}, {"ssim", c.ssim}};
}

// A wall image scaled to the reference's flux, display-encoded with its white,
// as someone facing the wall sees it.
std::string displayPng(const Image& linear, const Image& reference, bool reflective) {
    Image scaled = linear;
    const double total = sum(linear);
    const double scale = total > 0.0 ? sum(reference) / total : 0.0;
    for (float& v : scaled.pixels) v = static_cast<float>(v * scale);
    return encodePngGrey8(viewerFromWall(encodeForDisplay(scaled, maxValue(reference)), reflective));
}

}  // namespace

void addDesignCommand(CLI::App& app, DesignCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("design", "Design the whole lens for a picture: mixture, surface, mesh, caustic");
    sub->add_option("IMAGE", c.image, "Target picture (PNG or JPEG)")->required();
    sub->add_option("-o,--output", c.output_dir, "Directory to write into (created if missing)")->required();
    sub->add_option("--job", c.job, "Job file (TOML); default: the paper's setup (configs/jobs/paper.toml)");
    sub->add_option("--mixture", c.mixture, "Design from this mixture.json (made for the same image and width) instead of decomposing");
    sub->add_option("--mode", c.mode, "How patches become one surface: patches (default) or global");
    sub->callback([&selected] { selected = true; });
}

DesignJob designJob(const DesignCommand& c) {
    DesignJob job;
    if (c.job) readJobFile(*c.job, job);
    if (c.mode) job.assembly.mode = parseAssemblyMode(*c.mode);
    if (!job.material.empty()) {
        const Material m = readMaterial(job.material);
        job.assembly.optics.ior = m.ior;
    }
    validate(job, c.job ? c.job->string() : std::string("the job"));
    return job;
}

void runDesign(const DesignCommand& c, bool show_progress) { designLens(c, show_progress); }

DesignResult designLens(const DesignCommand& c, bool show_progress) {
    const DesignJob job = designJob(c);
    if (std::filesystem::exists(c.output_dir) && !std::filesystem::is_directory(c.output_dir))
        throw InputError(c.output_dir.string() + ": exists and is not a directory");
    // The picture is what someone facing the wall should see; a mirror's is laid mirrored (target.h).
    const bool reflective = job.assembly.optics.reflective;
    const Target target = makeTarget(wallFromViewer(loadLuminance(c.image), reflective), job.decompose.width_mm);
    Decomposition d;
    if (c.mixture) {
        d.mixture = readMixture(*c.mixture);
        if (d.mixture.mirrored_for_mirror != reflective)
            throw InputError(c.mixture->string() + (reflective ? ": was made for a lens, not a mirror (its picture is not "
                                                                 "mirrored); decompose it with this job"
                                                               : ": was made for a mirror (its picture is mirrored); "
                                                                 "decompose it with this job"));
        if (std::abs(d.mixture.width_mm - target.width_mm) > 1e-6 * target.width_mm ||
            std::abs(d.mixture.height_mm - target.height_mm) > 1e-6 * target.height_mm)
            throw InputError(c.mixture->string() + ": its target is " + std::to_string(d.mixture.width_mm) + " x " +
                             std::to_string(d.mixture.height_mm) + " mm, the job's " + std::to_string(target.width_mm) +
                             " x " + std::to_string(target.height_mm) + " mm");
        if (static_cast<int>(d.mixture.gaussians.size()) != job.decompose.gaussians && job.assembly.rows)
            throw InputError(c.mixture->string() + ": has " + std::to_string(d.mixture.gaussians.size()) +
                             " kernels, the job's grid " + std::to_string(job.assembly.rows * job.assembly.cols));
    }
    spdlog::info("{}: {} x {} pixels, {:.2f} x {:.2f} mm on the wall", c.image.string(), target.image.width,
                 target.image.height, target.width_mm, target.height_mm);

    ProgressBar bar(show_progress);
    if (!c.mixture) {
        d = decompose(target, job.decompose, bar.callback());
        d.mixture.mirrored_for_mirror = reflective;
        bar.finish();
        spdlog::info("decomposed into {} kernels in {:.2f} s", d.mixture.gaussians.size(), d.timings.total_s);
    }

    const Assembly a = assembleLens(d.mixture, job.assembly, bar.callback());
    bar.finish();
    spdlog::info("assembled {} x {} patches of {} mm in {:.2f} s (assignment {:.2f} s, annealing {:.2f} s, "
                 "patches {:.2f} s): depth {:.3f} mm, steepest slope {:.3f}",
                 a.grid.cols, a.grid.rows, job.assembly.patch_mm, a.timings.total_s, a.timings.assignment_s,
                 a.timings.anneal_s, a.timings.patches_s, a.depth_range_mm, a.steepest_slope);

    TraceOptions t;
    t.photons = job.simulate_photons;
    t.seed = job.simulate_seed;
    t.normals = job.simulate_normals;
    t.point_light = job.assembly.optics.light.point;
    t.light_mm = job.assembly.optics.light.position_mm;
    t.wall = WallGrid{target.origin_mm, target.pixelMm(), target.image.width, target.image.height};
    validate(a.surface, t);
    const TraceResult trace = tracePhotons(a.surface, t, bar.callback());
    bar.finish();

    const Image render = renderMixture(d.mixture, target);
    const ImageComparison mixture_vs_target = compareToTarget(target.image, render);
    const ImageComparison caustic_vs_target = compareToTarget(target.image, trace.irradiance);
    const ImageComparison caustic_vs_mixture = compareToTarget(render, trace.irradiance);
    const PhotonAccounting& acc = trace.accounting;
    const double reached = acc.on_image_power + acc.off_image_power;
    const double inside = acc.traced_power > 0.0 ? acc.on_image_power / acc.traced_power : 0.0;

    nlohmann::json metrics;
    metrics["image"] = c.image.string();
    metrics["mixture_vs_target"] = comparisonJson(mixture_vs_target);
    metrics["mixture_vs_target"]["flux_inside_fraction"] = sum(render);
    metrics["caustic_vs_target"] = comparisonJson(caustic_vs_target);
    metrics["caustic_vs_mixture"] = comparisonJson(caustic_vs_mixture);
    metrics["caustic_flux_inside_fraction"] = inside;  // of all the light that left the lens
    metrics["caustic_flux_reached_wall_fraction"] = acc.traced_power > 0.0 ? reached / acc.traced_power : 0.0;
    metrics["total_internal_reflection_fraction"] =
        acc.traced_power > 0.0 ? acc.total_internal_reflection_power / acc.traced_power : 0.0;
    metrics["surface"] = {{"nx", a.surface.nx},
                          {"ny", a.surface.ny},
                          {"pixel_mm", a.surface.pixel_mm},
                          {"width_mm", a.surface.widthMm()},
                          {"height_mm", a.surface.heightMm()},
                          {"depth_range_mm", a.depth_range_mm},
                          {"steepest_slope", a.steepest_slope},
                          {"base_thickness_mm", a.surface.base_thickness_mm}};
    metrics["assembly"] = {{"mode", toString(job.assembly.mode)},
                           {"rows", a.grid.rows},
                           {"cols", a.grid.cols},
                           {"patch_mm", a.grid.patch_mm},
                           {"assignment_cost_mm2", a.assignment_cost_mm2},
                           {"max_patch_residual", a.max_patch_residual},
                           {"global_residual", a.global_residual},
                           {"border_step_before_levelling_mm", a.border_step_before_mm},
                           {"border_step_mm", a.border_step_mm},
                           {"height_residual_rms", a.heights.residual_rms}};
    metrics["timing_s"] = {{"decompose", d.timings.total_s},
                           {"assignment", a.timings.assignment_s},
                           {"anneal", a.timings.anneal_s},
                           {"heights", a.timings.heights_s},
                           {"patches", a.timings.patches_s},
                           {"integrate", a.timings.integrate_s},
                           {"trace", trace.seconds}};
    metrics["photons"] = acc.traced;

    nlohmann::json anneal_json;
    anneal_json["energy"] = a.anneal.energy;
    anneal_json["temperature"] = a.anneal.temperature;
    anneal_json["proposals"] = a.anneal.proposals;
    anneal_json["accepted"] = a.anneal.accepted;
    anneal_json["seconds"] = a.anneal.seconds;
    anneal_json["options"] = {{"sweeps", job.assembly.anneal.sweeps},
                              {"initial_temperature", job.assembly.anneal.initial_temperature},
                              {"final_temperature_ratio", job.assembly.anneal.final_temperature_ratio},
                              {"swap_radius_cells", job.assembly.anneal.swap_radius_cells},
                              {"compatibility_weight", job.assembly.anneal.compatibility_weight},
                              {"smoothness_weight", job.assembly.anneal.smoothness_weight},
                              {"seed", job.assembly.anneal.seed}};
    anneal_json["kernel_of_cell"] = a.kernel_of_cell;

    nlohmann::json mixture_json = c.mixture ? mixtureToJson(d.mixture) : decompositionToJson(d, job.decompose);
    mixture_json["image"] = c.image.string();
    mixture_json["metrics"] = {{"psnr_db", finiteOrNull(mixture_vs_target.psnr_db)},
                               {"ssim", mixture_vs_target.ssim},
                               {"flux_inside_fraction", sum(render)}};

    // Everything is computed; now write, each file whole or not at all.
    std::filesystem::create_directories(c.output_dir);
    const std::filesystem::path out = c.output_dir;
    writeJson(out / "mixture.json", mixture_json);
    writeFileAtomically(out / "mixture-render.png", displayPng(render, target.image, reflective));
    writeFileAtomically(out / "mixture-ellipses.png", encodePngRgb8(viewerFromWall(drawKernelEllipses(d.mixture, target, 2), reflective)));
    writeSurface(out / "surface.pfm", a.surface);
    writeFileAtomically(out / "caustic.png", displayPng(trace.irradiance, target.image, reflective));
    writeFileAtomically(out / "caustic.pfm", encodePfm(toFloatMap(viewerFromWall(trace.irradiance, reflective))));
    MeshOptions mesh_options;
    mesh_options.grid_mm = job.mesh_grid_mm;
    mesh_options.format = parseMeshFormat(job.mesh_format);
    const MeshReport mesh = exportMesh(a.surface, out / ("surface." + job.mesh_format), mesh_options);
    metrics["mesh"] = toJson(mesh);
    writeJson(out / "anneal.json", anneal_json);
    writeJson(out / "metrics.json", metrics);

    spdlog::info("mixture vs target: PSNR {:.2f} dB, SSIM {:.4f}", mixture_vs_target.psnr_db, mixture_vs_target.ssim);
    spdlog::info("caustic vs target: PSNR {:.2f} dB, SSIM {:.4f}; caustic vs mixture: SSIM {:.4f}; {:.2f}% of the light "
                 "inside the target",
                 caustic_vs_target.psnr_db, caustic_vs_target.ssim, caustic_vs_mixture.ssim, 100.0 * inside);
    spdlog::info("mesh: {} triangles on a {} mm grid, at most {:.4f} mm from the surface", mesh.triangles,
                 job.mesh_grid_mm, mesh.max_deviation_mm);
    spdlog::info("wrote {}", out.string());
    return DesignResult{job, target, std::move(d), a, t, trace, render, metrics};
}

}  // namespace caustic::cli
