#include "caustic/pipeline/run.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/io/pfm.h"
#include "caustic/core/lens/target.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"
#include "caustic/pipeline/config/machine_config.h"
#include "caustic/pipeline/plan_files.h"
#include "caustic/pipeline/run_report.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/plan.h"
#include "caustic/report/wave_check_section.h"
#include "json_figures.h"
#include "run_pictures.h"

namespace caustic::pipeline {
namespace {

namespace fs = std::filesystem;

// The distances of the focus strip, in units of the design distance D (the paper's Figure 13).
constexpr double kFocusFactors[] = {0.8, 0.9, 1.0, 1.1, 1.2};
// Standard cast PMMA block thicknesses (mm).
constexpr double kStockThicknessesMm[] = {10, 12, 15, 20, 25, 30, 40};

struct Run {
    RunOutcome& out;
    const fs::path& dir;
    const ProgressSink& progress;
    void warn(const std::string& w) {
        spdlog::warn("{}", w);
        out.warnings.push_back(w);
    }
};

// ---- 1. Design, and the block it is milled from.
void designStage(Run& r) {
    RunOutcome& o = r.out;
    o.design = design(o.job.design, {o.job.image, std::nullopt}, r.progress);
    o.mesh = writeDesignFiles(r.dir / "design", o.design);
}

void chooseStock(Run& r) {
    RunOutcome& o = r.out;
    const Surface& surface = o.design.assembly.surface;
    const Assembly& a = o.design.assembly;
    const planner::Machine& machine = o.job.machine;
    float t_max = 0.0f, t_min = std::numeric_limits<float>::infinity();
    for (float t : surface.thickness_mm) t_max = std::max(t_max, t), t_min = std::min(t_min, t);
    o.thickness_min_mm = t_min;
    o.thickness_max_mm = t_max;
    o.stock = o.job.stock;
    if (t_max > o.stock.thickness_mm) {
        planner::Stock& stock = o.stock;
        const double thick = standardStockThicknessMm(t_max);
        r.warn(fmt::format(
            "Deeper than the stock: the lens is {:.2f} mm thick ({:.2f} mm of relief on {:.2f} mm of base), "
            "more than the {:.0f} mm of the stock '{}'. It is planned, posted and dry-run on a {:.0f} mm "
            "block of the same {:.0f} x {:.0f} mm footprint instead: mount that block (stock.toml).",
            t_max, a.depth_range_mm, surface.base_thickness_mm, stock.thickness_mm, stock.name, thick, stock.size_x_mm,
            stock.size_y_mm));
        stock.thickness_mm = thick;
        stock.name = fmt::format("PMMA {:.0f} x {:.0f} x {:.0f}", stock.size_x_mm, stock.size_y_mm, thick);
        planner::validate(stock, machine, "the thicker block");
        o.stock_thickened = true;
    }
    if (a.depth_range_mm < kTooFlatSteps * machine.resolution_mm)
        r.warn(fmt::format(
            "Too flat to mill: the relief is {:.3f} mm deep, under {:.0f} of the machine's {:.2f} mm steps; "
            "the mill's quantisation will dominate the optics.",
            a.depth_range_mm, kTooFlatSteps, machine.resolution_mm));
}

// ---- 2. Plan: the part centred in the stock on the dry run's grid.
void planStage(Run& r) {
    RunOutcome& o = r.out;
    const MillJob& mj = o.job.design.mill;
    const Surface& surface = o.design.assembly.surface;
    planner::PlanOptions& po = o.mill.plan_options;
    po.axis = mj.axis[0];
    po.zigzag = !mj.one_way;
    po.tolerance_mm = mj.tolerance_mm;
    po.lattice_fine = mj.lattice;
    po.band = {mj.band_above_um * 1e-3, mj.band_below_um * 1e-3};
    po.margin_mm = mj.margin_mm;
    po.rough_tool = o.job.rough_tool;
    const double px = mj.dry_run_pixel_mm;
    po.offset_mm = Eigen::Vector2d(std::round(0.5 * (o.stock.size_x_mm - surface.widthMm()) / px) * px,
                                   std::round(0.5 * (o.stock.size_y_mm - surface.heightMm()) / px) * px);
    o.mill.plan = planner::planSurface(surface, o.job.machine, o.job.tool, o.stock, po, "design/surface.pfm",
                                       r.progress.callback());
    r.progress.done();
    writePlanDirectory(r.dir / "plan", o.mill.plan, o.job.machine, o.job.tool, o.stock, po, "design/surface.pfm",
                       surface.pixel_mm);
}

// The lattice fine pass's band measured on the program holding it, as read back,
// and recorded in its fine pass (so its sidecar carries it).
std::optional<planner::BandMeasure> recordBand(Run& r, PostedProgram& program) {
    const std::optional<BandReference> ref = planBandReference(r.out.mill.plan, r.out.mill.plan_options);
    return ref ? recordFineBand(program, *ref) : std::nullopt;
}

// ---- 3. Post both languages (post's defaults): one program each, or a job of one per tool.
// `output` names the files (job.rml: job.rml, or job.1.rml, job.2.rml, job.job.json).
void postLanguage(Run& r, postproc::Language lang, const fs::path& output, PostedJob& posted,
                  std::vector<std::string>& files, std::string& job_file, std::optional<planner::BandMeasure>& band) {
    RunOutcome& o = r.out;
    const planner::Toolpath& toolpath = o.mill.plan.toolpath;
    const fs::path where = fs::relative(output.parent_path(), r.dir);
    auto named = [&](const fs::path& p) { return (where / p.filename()).lexically_normal().string(); };
    if (planner::toolRuns(toolpath).size() < 2) {
        posted.programs.push_back(post(toolpath, o.job.machine, o.stock, lang));
        band = recordBand(r, posted.programs.back());
        writePostedProgram(output, posted.programs.front());
        files = {named(output)};
        return;
    }
    if (!o.mill.plan.touch_off_mm)
        throw InputError(
            "the job changes tools, but its passes leave no uncut strip of the stock's top face at least 1 mm wide to "
            "set each tool's Z origin on (the touch-off point): a larger stock or a smaller mill.margin_mm");
    fs::create_directories(output.parent_path());
    posted = postJob(toolpath, o.job.machine, o.stock, lang, *o.mill.plan.touch_off_mm, output);
    band = recordBand(r, posted.programs.back());
    writePostedJob(output, posted);
    for (const postproc::JobProgram& p : posted.job.programs) files.push_back(named(p.file));
    job_file = named(postproc::jobPath(output));
}

void postStage(Run& r) {
    MillOutcome& m = r.out.mill;
    postLanguage(r, postproc::Language::Rml1, r.dir / "job.rml", m.rml, m.rml_files, m.rml_job_file, m.rml_band);
    const bool job = !m.rml_job_file.empty();
    postLanguage(r, postproc::Language::Gcode, job ? r.dir / "gcode" / "job.nc" : r.dir / "job.nc", m.gcode,
                 m.gcode_files, m.gcode_job_file, m.gcode_band);
}

// ---- 4. Estimate them.
nlohmann::json estimateOf(const PostedJob& posted, const std::vector<std::string>& files, const std::string& job_file,
                          postproc::Language lang) {
    std::vector<nlohmann::json> programs;
    for (std::size_t k = 0; k < posted.programs.size(); ++k)
        programs.push_back(estimateJson(files[k], lang, posted.programs[k].parsed, posted.programs[k].estimate));
    return job_file.empty() ? programs.front() : jobEstimateJson(job_file, posted.job, std::move(programs));
}

void estimateStage(Run& r) {
    const MillOutcome& m = r.out.mill;
    writeFileAtomically(r.dir / "estimate-rml.json",
                        estimateOf(m.rml, m.rml_files, m.rml_job_file, postproc::Language::Rml1).dump(2) + "\n");
    writeFileAtomically(r.dir / "estimate-gcode.json",
                        estimateOf(m.gcode, m.gcode_files, m.gcode_job_file, postproc::Language::Gcode).dump(2) + "\n");
    for (const PostedProgram& rml : m.rml.programs)
        for (const auto& p : rml.estimate.passes)
            if (!p.link_keeps_up)
                r.warn(fmt::format(
                    "Link too slow: pass '{}' needs {:.0f} B/s at its peak, the link carries {:.0f} B/s; the "
                    "mill waits for the cable ({} instead of {}).",
                    p.name, p.peak_link_bytes_s, rml.estimate.link_capacity_bytes_s, hms(p.link_limited_time_s),
                    hms(p.time_s)));
}

// ---- 5. Dry-run the RML-1 program on the simulated mill (a job's programs in order, each with its tool).
void dryRunStage(Run& r) {
    RunOutcome& o = r.out;
    const MillOutcome& m = o.mill;
    std::vector<const postproc::ParsedProgram*> programs;
    std::vector<planner::Tool> tools;
    for (std::size_t k = 0; k < m.rml.programs.size(); ++k) {
        programs.push_back(&m.rml.programs[k].parsed);
        const bool rough =
            o.job.rough_tool && k < m.rml.job.programs.size() && m.rml.job.programs[k].tool == o.job.rough_tool->name;
        tools.push_back(rough ? *o.job.rough_tool : o.job.tool);
    }
    o.dry_run = dryRunJob(programs, o.job.machine, tools, o.stock, o.job.design.mill.dry_run_pixel_mm, r.progress);
    const planner::Heightmap& milled = o.dry_run.back().milled;
    FloatMap map;
    map.width = milled.nx;
    map.height = milled.ny;
    map.values.assign(milled.z_mm.begin(), milled.z_mm.end());
    nlohmann::json j;
    if (m.rml_job_file.empty()) {
        j = dryRunJson(o.dry_run.front());
        j["program"] = "job.rml";
    } else {
        j = dryRunJobJson(o.dry_run, m.rml_files);
        j["program"] = m.rml_job_file;
    }
    writeFileAtomically(r.dir / "milled.pfm", encodePfm(map));
    writeFileAtomically(r.dir / "milled.json", j.dump(2) + "\n");
}

// ---- 6. The face the programs cut, in the optics frame, and its caustic.
// The finishing cone swept exactly along what the simulated mill executed of the
// last program, on what the earlier ones (a roughing end mill) left. Its Z is
// continuous: the machine's Z steps (a few wavelengths of delay, a tread of
// 10-20 um on the lens's slopes) are a grating, which rays cannot model and a
// 0.01 mm face cannot hold.
// The face the job cuts on `grid`: the last program swept, on what the earlier ones left.
OpticsFace cutFace(const RunOutcome& o, const planner::NodeGrid& grid, double mechanical_step_mm,
                   const ProgressSink& progress = {}) {
    planner::SweptFaceOptions so;
    so.mechanical_step_mm = mechanical_step_mm;
    const planner::Heightmap* floor = o.dry_run.size() > 1 ? &o.dry_run[o.dry_run.size() - 2].milled : nullptr;
    return sweptOpticsFace(o.dry_run.back().moves, o.job.tool, o.mill.plan.placement, o.design.assembly.surface, grid,
                           so, floor, progress);
}

void sweptFaceOf(Run& r) {
    RunOutcome& o = r.out;
    const double px = o.job.design.mill.face_pixel_mm;
    OpticsFace face = cutFace(o, planner::latticeFaceGrid(o.mill.plan.placement, px), 0.0, r.progress);
    o.milled = std::move(face.face);
    o.milled_face = {true, px, face.stats, face.seconds};
}

// A finishing tool the sweep does not know: the dry run's stock, on its own grid.
void dryRunFaceOf(Run& r) {
    RunOutcome& o = r.out;
    const Surface& surface = o.design.assembly.surface;
    const double px = o.job.design.mill.dry_run_pixel_mm;
    r.warn(
        fmt::format("The finishing tool '{}' is not a cone: the as-milled face traced is the dry run's stock at {} mm, "
                    "which cannot show the fine pass's lines or the machine's steps.",
                    o.job.tool.name, general(px)));
    Surface grid = surface;  // the design's optics on the dry run's grid
    grid.pixel_mm = px;
    grid.nx = static_cast<int>(std::floor(surface.widthMm() / px + 1e-9));
    grid.ny = static_cast<int>(std::floor(surface.heightMm() / px + 1e-9));
    grid.thickness_mm.assign(static_cast<std::size_t>(grid.nx) * grid.ny, 0.0f);
    o.milled = planner::opticsSurface(o.dry_run.back().milled, o.mill.plan.placement, grid);
    o.milled_face = {false, px, {}, 0.0};
}

void asMilledStage(Run& r) {
    RunOutcome& o = r.out;
    const Surface& surface = o.design.assembly.surface;
    if (o.job.tool.shape == planner::CutterShape::Cone)
        sweptFaceOf(r);
    else
        dryRunFaceOf(r);
    writeSurface(r.dir / "milled-surface.pfm", o.milled);
    const TraceResult trace = tracePhotons(o.milled, o.design.trace_options, r.progress.callback());
    r.progress.done();
    const Image& target = o.design.target.image;
    o.milled_vs_target = compareToTarget(target, trace.irradiance);
    o.milled_vs_ideal = compareToTarget(o.design.trace.irradiance, trace.irradiance);
    writePngGrey8(r.dir / "report" / "milled-caustic.png", wallDisplay(trace.irradiance, target, surface.reflective));
}

// ---- 7. A sample of patches by wave optics: each window's face swept at the wave
// check's pitch with the machine's Z steps, on what earlier programs left.
void waveStage(Run& r) {
    RunOutcome& o = r.out;
    const DesignJob& dj = o.job.design;
    if (dj.wave_patches == 0 || !o.milled_face.swept) return;
    const Surface& surface = o.design.assembly.surface;
    const double p = dj.wave_face_pixel_mm, machine_step_mm = o.job.machine.mechanical_step_z_mm;
    // Each window's face with the machine's Z steps, and with a continuous Z (what the
    // path alone does: the figure if the machine's Z is finer than its file says).
    auto window = [&](double step_mm) {
        return [&, step_mm](const Eigen::Vector2d& origin_mm, const Eigen::Vector2d& size_mm) {
            // A pitch wider each way: the nodes' footprint then covers the window.
            return cutFace(o,
                           planner::latticeFaceGrid(o.mill.plan.placement, p, origin_mm - Eigen::Vector2d::Constant(p),
                                                    size_mm + Eigen::Vector2d::Constant(2.0 * p)),
                           step_mm)
                .face;
        };
    };
    PatchWaveOptions wo;
    wo.patches = dj.wave_patches;
    wo.wave.wavelengths_nm = dj.wave_wavelengths_nm;
    // 0.1 mm, or as fine as the transform's cap reaches on one patch.
    wo.wave.wall.pixel_mm =
        std::max(0.1, finestWallPixelMm(wo.wave, o.design.assembly.grid.patch_mm, surface.distance_mm));
    o.wave = checkPatchesByWave(surface, window(machine_step_mm), o.design.assembly.grid, wo,
                                machine_step_mm > 0.0 ? MilledWindow(window(0.0)) : MilledWindow());
    for (const auto& [src, picture] :
         report::waveCheckSection(*o.wave, "report/wave", surface.reflective, kContinuousZLabel).pictures)
        writePngGrey8(r.dir / src, picture);
    if (const std::optional<std::string> w = report::waveCheckWarning(*o.wave, 0.7, kContinuousZLabel)) r.warn(*w);
}

// ---- 8. Both walls again under the job's light source (the sun's, by default).
void sourceStage(Run& r) {
    RunOutcome& o = r.out;
    const Surface& surface = o.design.assembly.surface;
    const Image& target = o.design.target.image;
    o.under_source = traceUnderSource(surface, o.milled, o.design.trace_options, o.job.design.source_deg, target,
                                      r.progress.callback());
    r.progress.done();
    writePngGrey8(r.dir / "report" / "source-caustic.png",
                  wallDisplay(o.under_source.designed, target, surface.reflective));
    writePngGrey8(r.dir / "report" / "source-milled-caustic.png",
                  wallDisplay(o.under_source.milled, target, surface.reflective));
}

// ---- 9. The focus strip: the ideal lens's caustic at 0.8 ... 1.2 D.
void focusStage(Run& r) {
    RunOutcome& o = r.out;
    const Surface& surface = o.design.assembly.surface;
    const Image& target = o.design.target.image;
    for (double f : kFocusFactors) {
        TraceOptions t = o.design.trace_options;
        t.distance_mm = f * o.job.design.assembly.optics.distance_mm;
        const TraceResult trace = tracePhotons(surface, t, r.progress.callback());
        FocusPoint p{f, t.distance_mm, compareToTarget(target, trace.irradiance),
                     fmt::format("report/focus-{:.1f}.png", f)};
        writePngGrey8(r.dir / p.picture, wallDisplay(trace.irradiance, target, surface.reflective));
        o.focus.push_back(p);
    }
    r.progress.done();
}

// The programs' time in all (the tool changes are the operator's, not timed).
double programsTimeS(const PostedJob& posted, bool with_link) {
    double s = 0.0;
    for (const PostedProgram& p : posted.programs) s += with_link ? p.estimate.link_limited_time_s : p.estimate.time_s;
    return s;
}

// Where the tip goes, on the table: the park position and every move's end.
planner::Box3 tipBoxOnTable(const planner::Toolpath& path, const planner::Stock& stock) {
    planner::Box3 box;
    box.lo = {1e300, 1e300, 1e300};
    box.hi = {-1e300, -1e300, -1e300};
    auto extend = [&](const planner::Point3& m) {
        const planner::Point3 t = planner::tableFromMachine(stock, m);
        box.lo = {std::min(box.lo.x_mm, t.x_mm), std::min(box.lo.y_mm, t.y_mm), std::min(box.lo.z_mm, t.z_mm)};
        box.hi = {std::max(box.hi.x_mm, t.x_mm), std::max(box.hi.y_mm, t.y_mm), std::max(box.hi.z_mm, t.z_mm)};
        box.empty = false;
    };
    extend(path.park_mm);
    for (const auto& pass : path.passes)
        for (const auto& m : pass.moves) extend(m.to);
    return box;
}

// ---- 10. The report's pictures and plots, and the page.
void reportStage(Run& r, const StepClock& clock) {
    RunOutcome& o = r.out;
    writeRunPictures(r.dir, o);
    if (o.stock_thickened)
        writeFileAtomically(
            r.dir / "stock.toml",
            stockToml(o.stock, "Thicker than the job's stock '" + o.job.stock.name + "', which the lens (" +
                                   fixed(o.thickness_max_mm, 2) + " mm) does not fit."));
    o.tip_table_mm = tipBoxOnTable(o.mill.plan.toolpath, o.stock);
    o.steps = clock.steps();
    o.seconds = clock.elapsedS();
    const report::HtmlReport page = runReportPage(o);
    o.html = report::renderHtml(page);
    for (const std::string& src : report::imageSources(page))
        if (!fs::exists(r.dir / src)) throw std::logic_error("the report shows a missing picture: " + src);
}

}  // namespace

SourceWalls traceUnderSource(const Surface& designed, const Surface& milled, const TraceOptions& collimated,
                             double source_deg, const Image& target, const Progress& progress) {
    TraceOptions t = collimated;
    t.source_deg = source_deg;
    SourceWalls w;
    w.source_deg = source_deg;
    w.designed = tracePhotons(designed, t, progress).irradiance;
    w.milled = tracePhotons(milled, t, progress).irradiance;
    w.designed_vs_target = compareToTarget(target, w.designed);
    w.milled_vs_target = compareToTarget(target, w.milled);
    return w;
}

std::string sourceLabel(double source_deg) {
    std::string label = source_deg == kSunSourceDeg ? "in sunlight (" : "under the job's light, ";
    label += general(source_deg);
    label += source_deg == kSunSourceDeg ? "\u00b0)" : "\u00b0";
    return label;
}

double standardStockThicknessMm(double t) {
    for (double s : kStockThicknessesMm)
        if (t <= s) return s;
    throw InputError("the lens is " + fixed(t, 2) + " mm thick, more than the thickest stock block (" +
                     fixed(kStockThicknessesMm[std::size(kStockThicknessesMm) - 1], 0) + " mm)");
}

RunJob loadRunJob(const fs::path& image, const std::optional<fs::path>& job_file) {
    RunJob j;
    j.image = image;
    j.job_file = job_file;
    j.design = loadDesignJob(job_file);
    const MillJob& mj = j.design.mill;
    MillSetup mill = readMillSetup(mj);
    j.machine = std::move(mill.machine);
    j.tool = std::move(mill.tool);
    j.stock = std::move(mill.stock);
    j.rough_tool = std::move(mill.rough_tool);
    const std::string where = job_file ? job_file->string() : std::string("the job");
    const double steps = mj.dry_run_pixel_mm / j.machine.resolution_mm;
    if (std::abs(steps - std::round(steps)) > 1e-6)
        throw InputError(where + ": dry_run.pixel_mm = " + fixed(mj.dry_run_pixel_mm, 4) +
                         " must be a whole number of the machine's " + fixed(j.machine.resolution_mm, 4) + " mm steps");
    (void)loadLuminance(image, targetImageOptions());  // a bad picture fails here, not after a minute
    return j;
}

RunOutcome runJob(const RunJob& job, const fs::path& dir, StepClock& clock, const ProgressSink& progress) {
    RunOutcome out;
    out.job = job;
    Run r{out, dir, progress};
    fs::create_directories(dir / "report");
    auto step = [&](const char* name, auto&& stage) {
        clock.begin(name);
        stage();
        clock.end();
    };
    step("design", [&] { designStage(r); });
    chooseStock(r);
    step("plan", [&] { planStage(r); });
    step("post", [&] { postStage(r); });
    step("estimate", [&] { estimateStage(r); });
    step("dry-run", [&] { dryRunStage(r); });
    step("simulate as milled", [&] { asMilledStage(r); });
    step("wave optics", [&] { waveStage(r); });
    step("simulate under the source", [&] { sourceStage(r); });
    step("focus strip", [&] { focusStage(r); });
    step("report", [&] { reportStage(r, clock); });
    out.steps = clock.steps();  // run.json's, with the report's
    return out;
}

nlohmann::json runJson(const RunOutcome& o) {
    const RunJob& job = o.job;
    nlohmann::json rj;
    rj["image"] = job.image.string();
    rj["job"] = job.job_file ? job.job_file->string() : "";
    rj["machine"] = job.machine.name;
    rj["tool"] = job.tool.name;
    rj["stock"] = {{"name", o.stock.name},
                   {"size_mm", {o.stock.size_x_mm, o.stock.size_y_mm, o.stock.thickness_mm}},
                   {"thickened", o.stock_thickened},
                   {"job_stock", job.stock.name}};
    rj["warnings"] = o.warnings;
    rj["metrics"] = {{"caustic_vs_target", comparisonJson(o.design.metrics.caustic_vs_target)},
                     {"milled_vs_target", comparisonJson(o.milled_vs_target)},
                     {"milled_vs_ideal_ssim", o.milled_vs_ideal.ssim}};
    const SourceWalls& u = o.under_source;
    rj["metrics"]["under_source"] = {{"source_deg", u.source_deg},
                                     {"label", sourceLabel(u.source_deg)},
                                     {"caustic_vs_target", comparisonJson(u.designed_vs_target)},
                                     {"milled_vs_target", comparisonJson(u.milled_vs_target)}};
    nlohmann::json fj = nlohmann::json::array();
    for (const FocusPoint& f : o.focus)
        fj.push_back(
            {{"factor", f.factor}, {"distance_mm", f.distance_mm}, {"ssim", f.vs_target.ssim}, {"file", f.picture}});
    rj["focus"] = fj;
    const MillOutcome& m = o.mill;
    rj["estimate_s"] = {{"planner", m.plan.estimate.time_s},
                        {"rml", programsTimeS(m.rml, false)},
                        {"gcode", programsTimeS(m.gcode, false)},
                        {"rml_with_link", programsTimeS(m.rml, true)},
                        {"dry_run_simulated", dryRunTotals(o.dry_run).simulated_time_s}};
    if (!m.rml_job_file.empty()) {
        // The job: each tool's program in both languages, and the change between them.
        rj["rough_tool"] = job.rough_tool ? job.rough_tool->name : "";
        nlohmann::json programs = nlohmann::json::array();
        for (std::size_t k = 0; k < m.rml.programs.size(); ++k) {
            const postproc::JobProgram& p = m.rml.job.programs[k];
            const postproc::ProgramEstimate& re = m.rml.programs[k].estimate;
            programs.push_back({{"tool", p.tool},
                                {"passes", p.passes},
                                {"rml", m.rml_files[k]},
                                {"gcode", m.gcode_files.at(k)},
                                {"estimate_s",
                                 {{"rml", re.time_s},
                                  {"gcode", m.gcode.programs.at(k).estimate.time_s},
                                  {"rml_with_link", re.link_limited_time_s},
                                  {"dry_run_simulated", o.dry_run.at(k).simulated_time_s}}},
                                {"removed_mm3", o.dry_run.at(k).removed_mm3}});
        }
        const planner::Point3& t = m.rml.job.touch_off_mm;
        nlohmann::json changes = nlohmann::json::array();
        for (std::size_t k = 1; k < m.rml.programs.size(); ++k)
            changes.push_back({{"before_program", k + 1}, {"operator", postproc::changeInstruction(m.rml.job, k)}});
        rj["job_programs"] = {{"rml", m.rml_job_file},
                              {"gcode", m.gcode_job_file},
                              {"touch_off_mm", {t.x_mm, t.y_mm, t.z_mm}},
                              {"programs", programs},
                              {"tool_changes", changes}};
    }
    if (m.rml_band && m.gcode_band) {
        auto band = [](const planner::BandMeasure& b) {
            return nlohmann::json{{"max_above_um", b.max_above_mm * 1e3},
                                  {"max_below_um", b.max_below_mm * 1e3},
                                  {"line_mm", b.line_mm},
                                  {"outside_band_mm", b.outside_mm}};
        };
        rj["fine_band_as_posted"] = {{"rml", band(*m.rml_band)}, {"gcode", band(*m.gcode_band)}};
    }
    rj["dry_run_pixel_mm"] = job.design.mill.dry_run_pixel_mm;
    if (o.wave) {
        nlohmann::json patches = nlohmann::json::array();
        for (const PatchWave& p : o.wave->patches)
            patches.push_back({{"cell", p.cell},
                               {"centre_mm", {p.centre_mm.x(), p.centre_mm.y()}},
                               {"designed_kept", p.designed_kept},
                               {"milled_kept", p.milled_kept},
                               {"continuous_z_kept", p.alternative ? nlohmann::json(p.alternative_kept) : nullptr},
                               {"pitch_um", p.milled.pitch_mm * 1e3},
                               {"milled_aliased_share", p.milled.aliased_share}});
        rj["wave_check"] = {
            {"patches", patches},
            {"mean_designed_kept", o.wave->mean_designed_kept},
            {"mean_milled_kept", o.wave->mean_milled_kept},
            {"mean_continuous_z_kept",
             o.wave->patches.front().alternative ? nlohmann::json(o.wave->mean_alternative_kept) : nullptr},
            {"wavelengths_nm", job.design.wave_wavelengths_nm},
            {"face_pixel_mm", job.design.wave_face_pixel_mm},
            {"mechanical_step_z_mm", job.machine.mechanical_step_z_mm},
            {"seconds", o.wave->seconds}};
    }
    const AsMilledFace& f = o.milled_face;
    rj["as_milled_face"] = {{"swept", f.swept},
                            {"pixel_mm", f.pixel_mm},
                            {"nodes", {o.milled.nx, o.milled.ny}},
                            {"mechanical_step_z_mm", 0.0},  // rays: the Z continuous (sweptFaceOf)
                            {"moves_below_top", f.stats.segments},
                            {"evaluations", f.stats.evaluations},
                            {"tiles", f.stats.tiles},
                            {"seconds", f.seconds}};
    nlohmann::json steps = nlohmann::json::array();
    for (const StepTime& s : o.steps)
        steps.push_back({{"step", s.name}, {"seconds", s.seconds}, {"peak_rss_mb", s.peak_rss_mb}});
    rj["steps"] = steps;
    rj["seconds"] = o.seconds;
    rj["peak_rss_mb"] = peakRssMb();
    return rj;
}

}  // namespace caustic::pipeline
