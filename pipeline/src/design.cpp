#include "caustic/pipeline/design.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "caustic/core/decomposition/mixture_render.h"
#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/io/mixture_io.h"
#include "caustic/core/io/pfm.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/util/error.h"
#include "json_figures.h"

namespace caustic::pipeline {
namespace {

// A reused mixture must have been made for this picture, width and grid.
void checkMixture(const GaussianMixture& m, const std::filesystem::path& file, const Target& target,
                  const DesignJob& job) {
    const bool reflective = job.assembly.optics.reflective;
    if (m.mirrored_for_mirror != reflective)
        throw InputError(file.string() + (reflective ? ": was made for a lens, not a mirror (its picture is not "
                                                       "mirrored); decompose it with this job"
                                                     : ": was made for a mirror (its picture is mirrored); "
                                                       "decompose it with this job"));
    if (std::abs(m.width_mm - target.width_mm) > 1e-6 * target.width_mm ||
        std::abs(m.height_mm - target.height_mm) > 1e-6 * target.height_mm)
        throw InputError(file.string() + ": its target is " + std::to_string(m.width_mm) + " x " +
                         std::to_string(m.height_mm) + " mm, the job's " + std::to_string(target.width_mm) + " x " +
                         std::to_string(target.height_mm) + " mm");
    if (static_cast<int>(m.gaussians.size()) != job.decompose.gaussians && job.assembly.rows)
        throw InputError(file.string() + ": has " + std::to_string(m.gaussians.size()) + " kernels, the job's grid " +
                         std::to_string(job.assembly.rows * job.assembly.cols));
}

TraceOptions traceOptions(const DesignJob& job, const Target& target) {
    TraceOptions t;
    t.photons = job.simulate_photons;
    t.seed = job.simulate_seed;
    t.normals = job.simulate_normals;
    t.point_light = job.assembly.optics.light.point;
    t.light_mm = job.assembly.optics.light.position_mm;
    t.wall = WallGrid{target.origin_mm, target.pixelMm(), target.image.width, target.image.height};
    return t;
}

DesignMetrics measure(const Target& target, const Image& render, const TraceResult& trace) {
    DesignMetrics m;
    m.mixture_vs_target = compareToTarget(target.image, render);
    m.mixture_flux_inside_fraction = sum(render);
    m.caustic_vs_target = compareToTarget(target.image, trace.irradiance);
    m.caustic_vs_mixture = compareToTarget(render, trace.irradiance);
    const PhotonAccounting& acc = trace.accounting;
    const double reached = acc.on_image_power + acc.off_image_power;
    if (acc.traced_power > 0.0) {
        m.caustic_flux_inside_fraction = acc.on_image_power / acc.traced_power;
        m.caustic_flux_reached_wall_fraction = reached / acc.traced_power;
        m.total_internal_reflection_fraction = acc.total_internal_reflection_power / acc.traced_power;
    }
    m.photons = acc.traced;
    return m;
}

nlohmann::json metricsJson(const DesignOutcome& o, const MeshReport& mesh) {
    const Assembly& a = o.assembly;
    const DesignMetrics& m = o.metrics;
    nlohmann::json j;
    j["image"] = o.inputs.image.string();
    j["mixture_vs_target"] = comparisonJson(m.mixture_vs_target);
    j["mixture_vs_target"]["flux_inside_fraction"] = m.mixture_flux_inside_fraction;
    j["caustic_vs_target"] = comparisonJson(m.caustic_vs_target);
    j["caustic_vs_mixture"] = comparisonJson(m.caustic_vs_mixture);
    j["caustic_flux_inside_fraction"] = m.caustic_flux_inside_fraction;
    j["caustic_flux_reached_wall_fraction"] = m.caustic_flux_reached_wall_fraction;
    j["total_internal_reflection_fraction"] = m.total_internal_reflection_fraction;
    j["surface"] = {{"nx", a.surface.nx},
                    {"ny", a.surface.ny},
                    {"pixel_mm", a.surface.pixel_mm},
                    {"width_mm", a.surface.widthMm()},
                    {"height_mm", a.surface.heightMm()},
                    {"depth_range_mm", a.depth_range_mm},
                    {"steepest_slope", a.steepest_slope},
                    {"base_thickness_mm", a.surface.base_thickness_mm}};
    j["assembly"] = {{"mode", toString(o.job.assembly.mode)},
                     {"rows", a.grid.rows},
                     {"cols", a.grid.cols},
                     {"patch_mm", a.grid.patch_mm},
                     {"assignment_cost_mm2", a.assignment_cost_mm2},
                     {"max_patch_residual", a.max_patch_residual},
                     {"global_residual", a.global_residual},
                     {"border_step_before_levelling_mm", a.border_step_before_mm},
                     {"border_step_mm", a.border_step_mm},
                     {"height_residual_rms", a.heights.residual_rms}};
    j["timing_s"] = {{"decompose", o.decomposition.timings.total_s},
                     {"assignment", a.timings.assignment_s},
                     {"anneal", a.timings.anneal_s},
                     {"heights", a.timings.heights_s},
                     {"patches", a.timings.patches_s},
                     {"integrate", a.timings.integrate_s},
                     {"trace", o.trace.seconds}};
    j["photons"] = m.photons;
    j["mesh"] = toJson(mesh);
    return j;
}

nlohmann::json annealJson(const DesignOutcome& o) {
    const Assembly& a = o.assembly;
    const AnnealOptions& opt = o.job.assembly.anneal;
    nlohmann::json j;
    j["energy"] = a.anneal.energy;
    j["temperature"] = a.anneal.temperature;
    j["proposals"] = a.anneal.proposals;
    j["accepted"] = a.anneal.accepted;
    j["seconds"] = a.anneal.seconds;
    j["options"] = {{"sweeps", opt.sweeps},
                    {"initial_temperature", opt.initial_temperature},
                    {"final_temperature_ratio", opt.final_temperature_ratio},
                    {"swap_radius_cells", opt.swap_radius_cells},
                    {"compatibility_weight", opt.compatibility_weight},
                    {"smoothness_weight", opt.smoothness_weight},
                    {"seed", opt.seed}};
    j["kernel_of_cell"] = a.kernel_of_cell;
    return j;
}

nlohmann::json mixtureFileJson(const DesignOutcome& o) {
    nlohmann::json j = o.inputs.mixture ? mixtureToJson(o.decomposition.mixture)
                                        : decompositionToJson(o.decomposition, o.job.decompose);
    j["image"] = o.inputs.image.string();
    j["metrics"] = {{"psnr_db", finiteOrNull(o.metrics.mixture_vs_target.psnr_db)},
                    {"ssim", o.metrics.mixture_vs_target.ssim},
                    {"flux_inside_fraction", o.metrics.mixture_flux_inside_fraction}};
    return j;
}

}  // namespace

Image wallDisplay(const Image& linear, const Image& reference, bool reflective) {
    Image scaled = linear;
    const double total = sum(linear);
    const double k = total > 0.0 ? sum(reference) / total : 0.0;
    for (float& v : scaled.pixels) v = static_cast<float>(v * k);
    return viewerFromWall(encodeForDisplay(scaled, maxValue(reference)), reflective);
}

DesignOutcome design(const DesignJob& job, const DesignInputs& inputs, const ProgressSink& progress) {
    // The picture is what someone facing the wall should see; a mirror's is laid mirrored (target.h).
    const bool reflective = job.assembly.optics.reflective;
    DesignOutcome o{job,
                    inputs,
                    makeTarget(wallFromViewer(loadLuminance(inputs.image, targetImageOptions()), reflective),
                               job.decompose.width_mm),
                    {},
                    {},
                    {},
                    {},
                    {},
                    {}};
    const Target& target = o.target;
    if (inputs.mixture) {
        o.decomposition.mixture = readMixture(*inputs.mixture);
        checkMixture(o.decomposition.mixture, *inputs.mixture, target, job);
    }
    spdlog::info("{}: {} x {} pixels, {:.2f} x {:.2f} mm on the wall", inputs.image.string(), target.image.width,
                 target.image.height, target.width_mm, target.height_mm);

    if (!inputs.mixture) {
        o.decomposition = decompose(target, job.decompose, progress.callback());
        o.decomposition.mixture.mirrored_for_mirror = reflective;
        progress.done();
        spdlog::info("decomposed into {} kernels in {:.2f} s", o.decomposition.mixture.gaussians.size(),
                     o.decomposition.timings.total_s);
    }

    o.assembly = assembleLens(o.decomposition.mixture, job.assembly, progress.callback());
    progress.done();
    const Assembly& a = o.assembly;
    spdlog::info(
        "assembled {} x {} patches of {} mm in {:.2f} s (assignment {:.2f} s, annealing {:.2f} s, "
        "patches {:.2f} s): depth {:.3f} mm, steepest slope {:.3f}",
        a.grid.cols, a.grid.rows, job.assembly.patch_mm, a.timings.total_s, a.timings.assignment_s, a.timings.anneal_s,
        a.timings.patches_s, a.depth_range_mm, a.steepest_slope);

    o.trace_options = traceOptions(job, target);
    validate(a.surface, o.trace_options);
    o.trace = tracePhotons(a.surface, o.trace_options, progress.callback());
    progress.done();

    o.render = renderMixture(o.decomposition.mixture, target);
    o.metrics = measure(target, o.render, o.trace);
    return o;
}

MeshReport writeDesignFiles(const std::filesystem::path& out, const DesignOutcome& o) {
    const bool reflective = o.job.assembly.optics.reflective;
    const Image& target = o.target.image;
    std::filesystem::create_directories(out);
    writeJson(out / "mixture.json", mixtureFileJson(o));
    writePngGrey8(out / "mixture-render.png", wallDisplay(o.render, target, reflective));
    writePngRgb8(out / "mixture-ellipses.png",
                 viewerFromWall(drawKernelEllipses(o.decomposition.mixture, o.target, 2), reflective));
    writeSurface(out / "surface.pfm", o.assembly.surface);
    writePngGrey8(out / "caustic.png", wallDisplay(o.trace.irradiance, target, reflective));
    writeFileAtomically(out / "caustic.pfm", encodePfm(toFloatMap(viewerFromWall(o.trace.irradiance, reflective))));
    MeshOptions mesh_options;
    mesh_options.grid_mm = o.job.mesh_grid_mm;
    mesh_options.format = parseMeshFormat(o.job.mesh_format);
    const MeshReport mesh = exportMesh(o.assembly.surface, out / ("surface." + o.job.mesh_format), mesh_options);
    writeJson(out / "anneal.json", annealJson(o));
    writeJson(out / "metrics.json", metricsJson(o, mesh));

    const DesignMetrics& m = o.metrics;
    spdlog::info("mixture vs target: PSNR {:.2f} dB, SSIM {:.4f}", m.mixture_vs_target.psnr_db,
                 m.mixture_vs_target.ssim);
    spdlog::info(
        "caustic vs target: PSNR {:.2f} dB, SSIM {:.4f}; caustic vs mixture: SSIM {:.4f}; {:.2f}% of the light "
        "inside the target",
        m.caustic_vs_target.psnr_db, m.caustic_vs_target.ssim, m.caustic_vs_mixture.ssim,
        100.0 * m.caustic_flux_inside_fraction);
    spdlog::info("mesh: {} triangles on a {} mm grid, at most {:.4f} mm from the surface", mesh.triangles,
                 o.job.mesh_grid_mm, mesh.max_deviation_mm);
    spdlog::info("wrote {}", out.string());
    return mesh;
}

}  // namespace caustic::pipeline
