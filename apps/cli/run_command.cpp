#include "cli/run_command.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/util/error.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/simulation/metrics.h"
#include "caustic/core/io/mixture_io.h"
#include "caustic/core/io/pfm.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/lens/target.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/plan.h"
#include "caustic/report/html_report.h"
#include "caustic/report/surface_pictures.h"
#include "caustic/report/svg_plot.h"
#include "cli/design_command.h"
#include "cli/estimate_command.h"
#include "cli/machine_config.h"
#include "cli/plan_command.h"
#include "cli/post_command.h"
#include "cli/progress_bar.h"
#include "cli/send_command.h"

namespace caustic::cli {
namespace {

namespace fs = std::filesystem;

// The distances of the focus strip, in units of the design distance D (the paper's Figure 13).
constexpr double kFocusFactors[] = {0.8, 0.9, 1.0, 1.1, 1.2};
// Standard cast PMMA block thicknesses (mm).
constexpr double kStockThicknessesMm[] = {10, 12, 15, 20, 25, 30, 40};
// A relief shallower than this many machine steps is "too flat to mill": the
// mill's z quantisation is then a large part of the optics (the paper gave up
// on Finckh et al.'s 0.07 mm lens for that reason).
constexpr double kTooFlatSteps = 10.0;

std::string fmt2(double v, int decimals = 2) { return fmt::format("{:.{}f}", v, decimals); }

std::string hms(double s) {
    const long t = std::lround(std::max(0.0, s));
    return fmt::format("{}:{:02}:{:02}", t / 3600, (t / 60) % 60, t % 60);
}

double peakRssMb() {
    rusage u{};
    ::getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss / 1024.0;  // kB on Linux
}

// A wall picture scaled to the target's flux, display-encoded with its white
// and turned as someone facing the wall sees it (as `caustic design` writes
// caustic.png), so pictures compare by eye.
Image wallDisplay(const Image& irradiance, const Image& target, bool reflective) {
    Image scaled = irradiance;
    const double total = sum(irradiance);
    const double k = total > 0.0 ? sum(target) / total : 0.0;
    for (float& v : scaled.pixels) v = static_cast<float>(v * k);
    return viewerFromWall(encodeForDisplay(scaled, maxValue(target)), reflective);
}

// Deletes a staging directory unless the run got to the end.
struct StagingGuard {
    fs::path dir;
    bool keep = false;
    ~StagingGuard() {
        if (keep || dir.empty()) return;
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
};

struct Step {
    std::string name;
    double seconds = 0.0;
    double peak_rss_mb = 0.0;
};

class StepClock {
  public:
    explicit StepClock(int total) : total_(total) {}
    void begin(const std::string& name) {
        name_ = name;
        ++index_;
        spdlog::info("[{}/{}] {}", index_, total_, name);
        start_ = std::chrono::steady_clock::now();
    }
    void end() {
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
        steps_.push_back({name_, s, peakRssMb()});
        spdlog::info("[{}/{}] {}: {:.1f} s", index_, total_, name_, s);
    }
    const std::vector<Step>& steps() const { return steps_; }

  private:
    int total_, index_ = 0;
    std::string name_;
    std::chrono::steady_clock::time_point start_;
    std::vector<Step> steps_;
};

std::string tomlString(const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
    }
    return out + "\"";
}

// A stock file readable by readStock (configs/stock/ format).
std::string stockToml(const planner::Stock& s, const std::string& why) {
    return fmt::format(
        "# The block `caustic run` milled this lens from. {}\n\n[stock]\nname = {}\nmaterial = \"PMMA\"             # for "
        "people\nsize_x_mm = {}             # extent along the machine's X (mm)\nsize_y_mm = {}             # extent "
        "along the machine's Y (mm)\nthickness_mm = {}          # table to top face (mm)\ntable_x_mm = {}            # "
        "the stock's lower-left corner on the table, machine X (mm)\ntable_y_mm = {}            # the stock's "
        "lower-left corner on the table, machine Y (mm)\ntable_z_mm = {}            # the stock's bottom above the "
        "lowest tip position (mm)\n",
        why, tomlString(s.name), s.size_x_mm, s.size_y_mm, s.thickness_mm, s.table_x_mm, s.table_y_mm, s.table_z_mm);
}

report::LinePlot linePlot(std::string title, std::string x_label, std::string y_label) {
    report::LinePlot p;
    p.title = std::move(title);
    p.x_label = std::move(x_label);
    p.y_label = std::move(y_label);
    return p;
}

}  // namespace

double standardStockThicknessMm(double t) {
    for (double s : kStockThicknessesMm)
        if (t <= s) return s;
    throw InputError("the lens is " + fmt2(t) + " mm thick, more than the thickest stock block (" +
                     fmt2(kStockThicknessesMm[std::size(kStockThicknessesMm) - 1], 0) + " mm)");
}

void addRunCommand(CLI::App& app, RunCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand(
        "run", "The whole flow: design, plan, post (RML-1 and G-code), estimate, dry-run, simulate as milled, report");
    sub->add_option("IMAGE", c.image, "Target picture (PNG or JPEG)")->required();
    sub->add_option("-o,--output", c.output_dir, "Directory of the run (index.html is the report)")->required();
    sub->add_option("--job", c.job,
                    "Job file (TOML; [mill] and [dry_run] set the milling); default: the paper's setup "
                    "(configs/jobs/paper.toml)");
    sub->callback([&selected] { selected = true; });
}

void runRun(const RunCommand& c, bool show_progress) {
    // ---- Everything is read and checked before any work or any file.
    DesignCommand dc;
    dc.image = c.image;
    dc.job = c.job;
    const DesignJob job = designJob(dc);
    const MillJob& mj = job.mill;
    const planner::Machine machine = mj.machine.empty() ? planner::Machine{} : readMachine(mj.machine);
    planner::Tool tool = mj.tool.empty() ? planner::Tool{} : readTool(mj.tool);
    if (mj.draft_stepover_mm) tool.draft.stepover_mm = *mj.draft_stepover_mm;
    if (mj.fine_stepover_mm) tool.fine.stepover_mm = *mj.fine_stepover_mm;
    planner::validate(tool, mj.tool.empty() ? std::string("the built-in tool") : mj.tool.string());
    const planner::Stock job_stock = mj.stock.empty() ? planner::Stock{} : readStock(mj.stock, machine);
    const std::string where = c.job ? c.job->string() : std::string("the job");
    const double steps = mj.dry_run_pixel_mm / machine.resolution_mm;
    if (std::abs(steps - std::round(steps)) > 1e-6)
        throw InputError(where + ": dry_run.pixel_mm = " + fmt2(mj.dry_run_pixel_mm, 4) +
                         " must be a whole number of the machine's " + fmt2(machine.resolution_mm, 4) + " mm steps");
    (void)loadLuminance(c.image);  // a bad picture fails here, not after a minute

    const fs::path out_abs = fs::absolute(c.output_dir).lexically_normal();
    const fs::path out = out_abs.filename().empty() ? out_abs.parent_path() : out_abs;
    bool replace = false;
    if (fs::exists(out)) {
        if (!fs::is_directory(out)) throw InputError(c.output_dir.string() + ": exists and is not a directory");
        if (!fs::is_empty(out)) {
            if (!fs::exists(out / "run.json"))
                throw InputError(c.output_dir.string() +
                                 ": exists, is not empty and is not an earlier run (no run.json); choose another directory");
            replace = true;
        }
    }
    const std::string tag = "." + out.filename().string() + ".partial-" + std::to_string(::getpid());
    StagingGuard guard{out.parent_path() / tag};
    const fs::path stage = guard.dir;
    fs::create_directories(out.parent_path());
    fs::remove_all(stage);
    fs::create_directories(stage / "report");

    std::vector<std::string> warnings;
    auto warn = [&](const std::string& w) {
        spdlog::warn("{}", w);
        warnings.push_back(w);
    };
    StepClock clock(9);
    const auto run_start = std::chrono::steady_clock::now();

    // ---- 1. Design.
    clock.begin("design");
    dc.output_dir = stage / "design";
    const DesignResult d = designLens(dc, show_progress);
    clock.end();
    const Surface& surface = d.assembly.surface;
    const Target& target = d.target;

    // The block: the job's, or a thicker one if the lens does not fit in it.
    float t_max = 0.0f, t_min = std::numeric_limits<float>::infinity();
    for (float t : surface.thickness_mm) t_max = std::max(t_max, t), t_min = std::min(t_min, t);
    planner::Stock stock = job_stock;
    bool stock_changed = false;
    if (t_max > stock.thickness_mm) {
        const double thick = standardStockThicknessMm(t_max);
        warn(fmt::format("Deeper than the stock: the lens is {:.2f} mm thick ({:.2f} mm of relief on {:.2f} mm of base), "
                         "more than the {:.0f} mm of the stock '{}'. It is planned, posted and dry-run on a {:.0f} mm "
                         "block of the same {:.0f} x {:.0f} mm footprint instead: mount that block (stock.toml).",
                         t_max, d.assembly.depth_range_mm, surface.base_thickness_mm, stock.thickness_mm, stock.name,
                         thick, stock.size_x_mm, stock.size_y_mm));
        stock.thickness_mm = thick;
        stock.name = fmt::format("PMMA {:.0f} x {:.0f} x {:.0f}", stock.size_x_mm, stock.size_y_mm, thick);
        planner::validate(stock, machine, "the thicker block");
        stock_changed = true;
    }
    if (d.assembly.depth_range_mm < kTooFlatSteps * machine.resolution_mm)
        warn(fmt::format("Too flat to mill: the relief is {:.3f} mm deep, under {:.0f} of the machine's {:.2f} mm steps; "
                         "the mill's quantisation will dominate the optics.",
                         d.assembly.depth_range_mm, kTooFlatSteps, machine.resolution_mm));

    // ---- 2. Plan: the part centred in the stock on the dry run's grid.
    clock.begin("plan");
    planner::PlanOptions po;
    po.axis = mj.axis[0];
    po.zigzag = !mj.one_way;
    po.tolerance_mm = mj.tolerance_mm;
    po.margin_mm = mj.margin_mm;
    const double px = mj.dry_run_pixel_mm;
    po.offset_mm = Eigen::Vector2d(std::round(0.5 * (stock.size_x_mm - surface.widthMm()) / px) * px,
                                   std::round(0.5 * (stock.size_y_mm - surface.heightMm()) / px) * px);
    planner::Plan plan;
    {
        ProgressBar bar(show_progress);
        plan = planner::planSurface(surface, machine, tool, stock, po, "design/surface.pfm", bar.callback());
    }
    writePlanDirectory(stage / "plan", plan, machine, tool, stock, po, "design/surface.pfm", surface.pixel_mm);
    clock.end();

    // ---- 3. Post both languages; 4. estimate them.
    clock.begin("post");
    PostCommand post_settings;  // post's defaults
    const PostedProgram rml = postToolpath(plan.toolpath, machine, stock, postproc::Language::Rml1, post_settings);
    writePostedProgram(stage / "job.rml", rml);
    const PostedProgram gcode = postToolpath(plan.toolpath, machine, stock, postproc::Language::Gcode, post_settings);
    writePostedProgram(stage / "job.nc", gcode);
    clock.end();
    clock.begin("estimate");
    writeFileAtomically(stage / "estimate-rml.json",
                        estimateJson("job.rml", postproc::Language::Rml1, rml.parsed, rml.estimate).dump(2) + "\n");
    writeFileAtomically(stage / "estimate-gcode.json",
                        estimateJson("job.nc", postproc::Language::Gcode, gcode.parsed, gcode.estimate).dump(2) + "\n");
    for (const auto& p : rml.estimate.passes)
        if (!p.link_keeps_up)
            warn(fmt::format("Link too slow: pass '{}' needs {:.0f} B/s at its peak, the link carries {:.0f} B/s; the "
                             "mill waits for the cable ({} instead of {}).",
                             p.name, p.peak_link_bytes_s, rml.estimate.link_capacity_bytes_s, hms(p.link_limited_time_s),
                             hms(p.time_s)));
    clock.end();

    // ---- 5. Dry-run the RML-1 program on the simulated mill.
    clock.begin("dry-run");
    const DryRunResult dry = dryRunProgram(rml.parsed, machine, tool, stock, px, show_progress);
    {
        FloatMap map;
        map.width = dry.milled.nx;
        map.height = dry.milled.ny;
        map.values.assign(dry.milled.z_mm.begin(), dry.milled.z_mm.end());
        nlohmann::json j = dry.sidecar;
        j["program"] = "job.rml";
        writeFileAtomically(stage / "milled.pfm", encodePfm(map));
        writeFileAtomically(stage / "milled.json", j.dump(2) + "\n");
    }
    clock.end();

    // ---- 6. The as-milled surface back in the optics frame, and its caustic.
    clock.begin("simulate as milled");
    Surface grid = surface;  // the design's optics on the dry run's grid
    grid.pixel_mm = px;
    grid.nx = static_cast<int>(std::floor(surface.widthMm() / px + 1e-9));
    grid.ny = static_cast<int>(std::floor(surface.heightMm() / px + 1e-9));
    grid.thickness_mm.assign(static_cast<std::size_t>(grid.nx) * grid.ny, 0.0f);
    const Surface milled = planner::opticsSurface(dry.milled, plan.placement, grid);
    writeSurface(stage / "milled-surface.pfm", milled);
    TraceResult milled_trace;
    {
        ProgressBar bar(show_progress);
        milled_trace = tracePhotons(milled, d.trace_options, bar.callback());
    }
    const ImageComparison milled_vs_target = compareToTarget(target.image, milled_trace.irradiance);
    const ImageComparison milled_vs_ideal = compareToTarget(d.trace.irradiance, milled_trace.irradiance);
    writePngGrey8(stage / "report" / "milled-caustic.png", wallDisplay(milled_trace.irradiance, target.image, surface.reflective));
    clock.end();

    // ---- 7. The focus strip: the ideal lens's caustic at 0.8 ... 1.2 D.
    clock.begin("focus strip");
    std::vector<std::pair<double, ImageComparison>> focus;
    {
        ProgressBar bar(show_progress);
        for (double f : kFocusFactors) {
            TraceOptions t = d.trace_options;
            t.distance_mm = f * job.assembly.optics.distance_mm;
            const TraceResult r = tracePhotons(surface, t, bar.callback());
            focus.emplace_back(f, compareToTarget(target.image, r.irradiance));
            writePngGrey8(stage / "report" / fmt::format("focus-{:.1f}.png", f), wallDisplay(r.irradiance, target.image, surface.reflective));
        }
    }
    clock.end();

    // ---- 8. The report's pictures and plots.
    clock.begin("report");
    const fs::path rep = stage / "report";
    writePngGrey8(rep / "target.png",
                  viewerFromWall(encodeForDisplay(target.image, maxValue(target.image)), surface.reflective));
    writePngGrey8(rep / "relief.png", report::shadedRelief(surface));
    writePngGrey8(rep / "milled-relief.png", report::shadedRelief(milled));
    const double lo = t_min, hi = t_max > t_min ? t_max : t_min + 1.0;
    writePngRgb8(rep / "heightmap.png", report::heightMapPicture(surface, lo, hi));
    writeFileAtomically(rep / "heightmap-scale.svg", report::svgColourBar(lo, hi, "glass thickness T (mm)", 400));
    {
        report::LinePlot p = linePlot("Annealing: energy per sweep", "sweep", "energy E = (C + S) / m^2");
        report::PlotSeries s;
        s.name = "E";
        for (std::size_t k = 0; k < d.assembly.anneal.energy.size(); ++k) {
            s.x.push_back(static_cast<double>(k));
            s.y.push_back(d.assembly.anneal.energy[k]);
        }
        p.series.push_back(s);
        writeFileAtomically(rep / "anneal.svg", report::svgLinePlot(p));
    }
    {
        report::LinePlot p = linePlot("EM: log-likelihood per iteration", "iteration",
                                      "mean ln f (f in mm^-2)");
        report::PlotSeries s;
        s.name = "log-likelihood";
        s.markers = d.decomposition.em.size() <= 60;
        for (std::size_t k = 0; k < d.decomposition.em.size(); ++k) {
            s.x.push_back(static_cast<double>(k));
            s.y.push_back(d.decomposition.em[k].log_likelihood);
        }
        p.series.push_back(s);
        writeFileAtomically(rep / "em.svg", report::svgLinePlot(p));
    }
    {
        report::LinePlot p = linePlot("Focus: caustic against the target", "distance / D", "SSIM, PSNR / 30 dB");
        report::PlotSeries ssim, psnr;
        ssim.name = "SSIM";
        ssim.markers = true;
        psnr.name = "PSNR / 30 dB";
        psnr.colour = "#d62728";
        psnr.markers = true;
        for (const auto& [f, cmp] : focus) {
            ssim.x.push_back(f), ssim.y.push_back(cmp.ssim);
            psnr.x.push_back(f), psnr.y.push_back(std::isfinite(cmp.psnr_db) ? cmp.psnr_db / 30.0 : std::nan(""));
        }
        p.series = {ssim, psnr};
        writeFileAtomically(rep / "focus.svg", report::svgLinePlot(p));
    }
    if (stock_changed)
        writeFileAtomically(stage / "stock.toml",
                            stockToml(stock, "Thicker than the job's stock '" + job_stock.name + "', which the lens (" +
                                                 fmt2(t_max) + " mm) does not fit."));

    // The envelope: where the tip goes, on the table.
    double ex0 = 1e300, ex1 = -1e300, ey0 = 1e300, ey1 = -1e300, ez0 = 1e300, ez1 = -1e300;
    auto extend = [&](const planner::Point3& m) {
        const planner::Point3 t = planner::tableFromMachine(stock, m);
        ex0 = std::min(ex0, t.x_mm), ex1 = std::max(ex1, t.x_mm);
        ey0 = std::min(ey0, t.y_mm), ey1 = std::max(ey1, t.y_mm);
        ez0 = std::min(ez0, t.z_mm), ez1 = std::max(ez1, t.z_mm);
    };
    extend(plan.toolpath.park_mm);
    for (const auto& pass : plan.toolpath.passes)
        for (const auto& m : pass.moves) extend(m.to);

    // ---- The page.
    const nlohmann::json& m = d.metrics;
    report::HtmlReport page;
    page.title = "caustic run: " + c.image.filename().string();
    page.subtitle = fmt::format(
        "{} kernels, {} x {} patches of {} mm ({:.1f} x {:.1f} mm lens), D = {:.0f} mm, index {:.3f}; {} with the {}, "
        "from {}. Job: {}.",
        d.decomposition.mixture.gaussians.size(), d.assembly.grid.cols, d.assembly.grid.rows, job.assembly.patch_mm,
        surface.widthMm(), surface.heightMm(), job.assembly.optics.distance_mm, surface.ior, machine.name, tool.name,
        stock.name, c.job ? c.job->string() : std::string("the built-in defaults (configs/jobs/paper.toml)"));
    page.warnings = warnings;
    using report::HtmlFigures;
    using report::HtmlImage;
    using report::HtmlParagraph;
    using report::HtmlSection;
    using report::HtmlTable;
    const int wall_px = 300;
    {
        HtmlSection s{"decomposition", "Target and mixture", {}};
        s.blocks.push_back(HtmlFigures{{
            {"report/target.png", fmt::format("The target: {} x {} pixels, {:.1f} x {:.1f} mm on the wall.",
                                              target.image.width, target.image.height, target.width_mm, target.height_mm),
             wall_px},
            {"design/mixture-ellipses.png",
             fmt::format("The {} kernels at one standard deviation.", d.decomposition.mixture.gaussians.size()), wall_px},
            {"design/mixture-render.png",
             fmt::format("The mixture's light: PSNR {:.2f} dB, SSIM {:.3f} against the target.",
                         m.at("mixture_vs_target").at("psnr_db").is_number() ? m.at("mixture_vs_target").at("psnr_db").get<double>()
                                                                       : INFINITY,
                         m.at("mixture_vs_target").at("ssim").get<double>()),
             wall_px},
        }});
        s.blocks.push_back(HtmlFigures{{{"report/em.svg",
                                         "The EM's log-likelihood per iteration (the last point: the final kernels); it "
                                         "never decreases.",
                                         0},
                                        {"report/anneal.svg",
                                         fmt::format("The annealing's energy per sweep ({} of {} swaps kept).",
                                                     d.assembly.anneal.accepted, d.assembly.anneal.proposals),
                                         0}}});
        page.sections.push_back(s);
    }
    {
        HtmlSection s{"surface", "The surface", {}};
        s.blocks.push_back(HtmlFigures{{
            {"report/relief.png", "The milled face as a shaded relief (light from the upper left), optics frame, +y up.",
             400},
            {"report/heightmap.png", fmt::format("Glass thickness T: {:.2f} to {:.2f} mm.", t_min, t_max), 400},
            {"report/heightmap-scale.svg", "T (mm)", 0},
        }});
        s.blocks.push_back(HtmlParagraph{fmt::format(
            "{} x {} samples of {} mm; relief {:.3f} mm deep on {:.2f} mm of base; steepest slope {:.2f}. Files: "
            "design/surface.pfm (+ .json, .png), design/surface.{}.",
            surface.nx, surface.ny, surface.pixel_mm, d.assembly.depth_range_mm, surface.base_thickness_mm,
            d.assembly.steepest_slope, job.mesh_format)});
        page.sections.push_back(s);
    }
    {
        HtmlSection s{"caustic", "The caustic: target, ideal surface, as milled", {}};
        s.blocks.push_back(HtmlFigures{{
            {"report/target.png", "The target.", wall_px},
            {"design/caustic.png",
             fmt::format("The designed surface's caustic: SSIM {:.3f} against the target, {:.3f} against the mixture.",
                         m.at("caustic_vs_target").at("ssim").get<double>(), m.at("caustic_vs_mixture").at("ssim").get<double>()),
             wall_px},
            {"report/milled-caustic.png",
             fmt::format("As milled (the dry run's stock at {} mm, back in the optics frame): SSIM {:.3f} against the "
                         "target, {:.3f} against the ideal caustic.",
                         px, milled_vs_target.ssim, milled_vs_ideal.ssim),
             wall_px},
        }});
        page.sections.push_back(s);
    }
    {
        HtmlSection s{"focus", "In and out of focus (the paper's Figure 13)", {}};
        HtmlFigures strip;
        for (const auto& [f, cmp] : focus)
            strip.images.push_back({fmt::format("report/focus-{:.1f}.png", f),
                                    fmt::format("{:.1f} D = {:.0f} mm: SSIM {:.3f}", f, f * job.assembly.optics.distance_mm,
                                                cmp.ssim),
                                    220});
        s.blocks.push_back(strip);
        s.blocks.push_back(HtmlFigures{{{"report/focus.svg", "Agreement with the target against the wall's distance.", 0}}});
        page.sections.push_back(s);
    }
    {
        HtmlSection s{"metrics", "Metrics", {}};
        HtmlTable t{{"quantity", "value"}, {}, {}};
        auto row = [&](std::string k, std::string v) { t.rows.push_back({std::move(k), std::move(v)}); };
        auto psnr = [](const nlohmann::json& j) {
            return j.at("psnr_db").is_number() ? fmt2(j.at("psnr_db").get<double>()) + " dB" : std::string("inf");
        };
        row("mixture vs target: PSNR / SSIM",
            psnr(m.at("mixture_vs_target")) + " / " + fmt2(m.at("mixture_vs_target").at("ssim").get<double>(), 3));
        row("caustic vs target: PSNR / SSIM",
            psnr(m.at("caustic_vs_target")) + " / " + fmt2(m.at("caustic_vs_target").at("ssim").get<double>(), 3));
        row("caustic vs mixture: SSIM", fmt2(m.at("caustic_vs_mixture").at("ssim").get<double>(), 3));
        row("as milled vs target: PSNR / SSIM",
            (std::isfinite(milled_vs_target.psnr_db) ? fmt2(milled_vs_target.psnr_db) + " dB" : std::string("inf")) +
                " / " + fmt2(milled_vs_target.ssim, 3));
        row("as milled vs ideal caustic: SSIM", fmt2(milled_vs_ideal.ssim, 3));
        row("light inside the target", fmt2(100.0 * m.at("caustic_flux_inside_fraction").get<double>()) + " %");
        row("total internal reflection", fmt2(100.0 * m.at("total_internal_reflection_fraction").get<double>(), 3) + " %");
        row("relief depth", fmt2(d.assembly.depth_range_mm, 3) + " mm");
        row("thickness", fmt2(t_min) + " to " + fmt2(t_max) + " mm");
        row("steepest slope", fmt2(d.assembly.steepest_slope, 3));
        row("border step after levelling (RMS)", fmt2(d.assembly.border_step_mm, 4) + " mm");
        row("mesh: triangles, largest gap", std::to_string(m.at("mesh").at("triangles").get<long long>()) + ", " +
                                                fmt2(m.at("mesh").at("deviation_mm").at("max").get<double>(), 4) + " mm");
        row("photons per picture", std::to_string(m.at("photons").get<long long>()));
        for (std::size_t k = 0; k < plan.figures.size(); ++k)
            row("simulated " + plan.toolpath.passes[k].name + " pass: gouge / residual max",
                fmt2(plan.figures[k].max_gouge_mm, 6) + " / " + fmt2(plan.figures[k].max_residual_mm, 4) + " mm");
        s.blocks.push_back(t);
        page.sections.push_back(s);
    }
    {
        HtmlSection s{"toolpaths", "Toolpaths, programs and time", {}};
        HtmlFigures previews;
        for (const auto& pass : plan.toolpath.passes)
            previews.images.push_back({"plan/" + pass.name + ".png",
                                       fmt::format("The stock after the {} pass ({} mm stepover along {}), as the "
                                                   "planner's removal simulation mills it, machine frame, +Y up.",
                                                   pass.name, pass.stepover_mm, std::string(1, pass.raster_axis)),
                                       360});
        previews.images.push_back({"report/milled-relief.png",
                                   fmt::format("The dry run's as-milled face ({} mm pixels) in the optics frame.", px),
                                   360});
        s.blocks.push_back(previews);
        HtmlTable t{{"pass", "moves", "cut (m)", "planner estimate", "RML-1 program", "G-code program", "with the link (RML-1)"},
                    {},
                    {}};
        for (std::size_t k = 0; k < plan.estimate.passes.size() && k < rml.estimate.passes.size(); ++k) {
            const auto& pe = plan.estimate.passes[k];
            const auto& re = rml.estimate.passes[k];
            const double ge = k < gcode.estimate.passes.size() ? gcode.estimate.passes[k].time_s : std::nan("");
            t.rows.push_back({pe.name, std::to_string(re.moves), fmt2(re.cut_mm / 1000.0, 1), hms(pe.time_s),
                              hms(re.time_s), hms(ge), hms(re.link_limited_time_s)});
        }
        t.rows.push_back({"total", "", fmt2(rml.estimate.cut_mm / 1000.0, 1), hms(plan.estimate.time_s),
                          hms(rml.estimate.time_s), hms(gcode.estimate.time_s), hms(rml.estimate.link_limited_time_s)});
        s.blocks.push_back(HtmlParagraph{
            fmt::format("Time per pass (h:mm:ss). The trapezoidal model uses the machine file's acceleration ({} mm/s^2) "
                        "and junction deviation ({} mm), unverified for the {}. The dry run on the simulated mill took "
                        "{} of simulated time (link and machine).",
                        machine.acceleration_mm_s2, machine.junction_deviation_mm, machine.name,
                        hms(dry.sidecar.at("simulated_time_s").get<double>()))});
        s.blocks.push_back(t);
        HtmlTable link{{"pass", "bytes", "needs on average (B/s)", "needs at its peak (B/s)", "the link carries (B/s)",
                        "keeps up"},
                       {},
                       {}};
        for (std::size_t k = 0; k < rml.estimate.passes.size(); ++k) {
            const auto& p = rml.estimate.passes[k];
            link.rows.push_back({p.name, fmt2(p.bytes, 0), fmt2(p.link_bytes_s, 0), fmt2(p.peak_link_bytes_s, 0),
                                 fmt2(rml.estimate.link_capacity_bytes_s, 0), p.link_keeps_up ? "yes" : "NO"});
            if (!p.link_keeps_up) link.bad_rows.push_back(static_cast<int>(k));
        }
        s.blocks.push_back(HtmlParagraph{fmt::format("The link-rate check of job.rml at {} baud, {} bits a byte:",
                                                     machine.baud_rate, machine.frame_bits)});
        s.blocks.push_back(link);
        s.blocks.push_back(HtmlParagraph{fmt::format(
            "Programs: job.rml (RML-1, {} bytes, {} commands) and job.nc (G-code, {} bytes, {} commands), each with its "
            "sidecar; toolpaths in plan/.",
            rml.program.text.size(), rml.program.commands.size(), gcode.program.text.size(),
            gcode.program.commands.size())});
        page.sections.push_back(s);
    }
    {
        HtmlSection s{"checks", "Checks", {}};
        HtmlTable t{{"check", "result"}, {}, {}};
        t.rows.push_back({"lens fits the stock",
                          stock_changed ? fmt::format("NO: {:.2f} mm in the job's {:.0f} mm stock; planned on {:.0f} mm "
                                                      "(stock.toml)",
                                                      t_max, job_stock.thickness_mm, stock.thickness_mm)
                                        : fmt::format("yes: {:.2f} mm in {:.0f} mm", t_max, stock.thickness_mm)});
        if (stock_changed) t.bad_rows.push_back(0);
        const bool flat = d.assembly.depth_range_mm < kTooFlatSteps * machine.resolution_mm;
        t.rows.push_back({"deep enough to mill",
                          fmt::format("{}: {:.3f} mm of relief, {:.0f} steps of {} mm", flat ? "NO" : "yes",
                                      d.assembly.depth_range_mm, d.assembly.depth_range_mm / machine.resolution_mm,
                                      machine.resolution_mm)});
        if (flat) t.bad_rows.push_back(1);
        t.rows.push_back({"inside the envelope",
                          fmt::format("yes: the tip stays in x {:.2f}..{:.2f}, y {:.2f}..{:.2f}, z {:.2f}..{:.2f} mm on "
                                      "the table, of {} x {} x {} mm",
                                      ex0, ex1, ey0, ey1, ez0, ez1, machine.envelope_x_mm, machine.envelope_y_mm,
                                      machine.envelope_z_mm)});
        bool link_ok = true;
        for (const auto& p : rml.estimate.passes) link_ok = link_ok && p.link_keeps_up;
        t.rows.push_back({"the link keeps up", link_ok ? "yes, every pass" : "NO (see the link-rate check)"});
        if (!link_ok) t.bad_rows.push_back(3);
        t.rows.push_back({"no gouge in the simulation",
                          plan.figures.empty() ? "not simulated"
                                               : fmt::format("{}: deepest cut below the target {:.2e} mm",
                                                             plan.figures.back().max_gouge_mm <= 1e-6 ? "yes" : "NO",
                                                             plan.figures.back().max_gouge_mm)});
        if (!plan.figures.empty() && plan.figures.back().max_gouge_mm > 1e-6) t.bad_rows.push_back(4);
        s.blocks.push_back(t);
        page.sections.push_back(s);
    }
    const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
    {
        std::string timing;
        for (const Step& st : clock.steps()) timing += fmt::format("{} {:.1f} s; ", st.name, st.seconds);
        page.footer = fmt::format("caustic run: {}total {:.1f} s, peak memory {:.0f} MB. Machine-readable: run.json.",
                                  timing, total_s, peakRssMb());
    }
    const std::string html = report::renderHtml(page);
    for (const std::string& src : report::imageSources(page))
        if (!fs::exists(stage / src)) throw std::logic_error("the report shows a missing picture: " + src);
    clock.end();

    // ---- 9. run.json and index.html, then the directory into place.
    clock.begin("finish");
    nlohmann::json rj;
    rj["image"] = c.image.string();
    rj["job"] = c.job ? c.job->string() : "";
    rj["machine"] = machine.name;
    rj["tool"] = tool.name;
    rj["stock"] = {{"name", stock.name},
                   {"size_mm", {stock.size_x_mm, stock.size_y_mm, stock.thickness_mm}},
                   {"thickened", stock_changed},
                   {"job_stock", job_stock.name}};
    rj["warnings"] = warnings;
    rj["metrics"] = {{"caustic_vs_target", m.at("caustic_vs_target")},
                     {"milled_vs_target", {{"psnr_db", std::isfinite(milled_vs_target.psnr_db) ? nlohmann::json(milled_vs_target.psnr_db) : nlohmann::json()},
                                           {"ssim", milled_vs_target.ssim}}},
                     {"milled_vs_ideal_ssim", milled_vs_ideal.ssim}};
    nlohmann::json fj = nlohmann::json::array();
    for (const auto& [f, cmp] : focus)
        fj.push_back({{"factor", f}, {"distance_mm", f * job.assembly.optics.distance_mm}, {"ssim", cmp.ssim},
                      {"file", fmt::format("report/focus-{:.1f}.png", f)}});
    rj["focus"] = fj;
    rj["estimate_s"] = {{"planner", plan.estimate.time_s},
                        {"rml", rml.estimate.time_s},
                        {"gcode", gcode.estimate.time_s},
                        {"rml_with_link", rml.estimate.link_limited_time_s},
                        {"dry_run_simulated", dry.sidecar.at("simulated_time_s")}};
    rj["dry_run_pixel_mm"] = px;
    nlohmann::json steps_json = nlohmann::json::array();
    for (const Step& st : clock.steps())
        steps_json.push_back({{"step", st.name}, {"seconds", st.seconds}, {"peak_rss_mb", st.peak_rss_mb}});
    rj["steps"] = steps_json;
    rj["seconds"] = total_s;
    rj["peak_rss_mb"] = peakRssMb();
    writeFileAtomically(stage / "index.html", html);
    writeFileAtomically(stage / "run.json", rj.dump(2) + "\n");

    if (replace) {
        const fs::path old = out.parent_path() / ("." + out.filename().string() + ".old-" + std::to_string(::getpid()));
        fs::remove_all(old);
        fs::rename(out, old);
        fs::rename(stage, out);
        fs::remove_all(old);
    } else {
        if (fs::exists(out)) fs::remove(out);  // empty
        fs::rename(stage, out);
    }
    guard.keep = true;
    clock.end();
    spdlog::info("wrote {} ({:.1f} s{}); open {}", c.output_dir.string(), total_s,
                 warnings.empty() ? std::string() : fmt::format(", {} warning(s)", warnings.size()),
                 (c.output_dir / "index.html").string());
}

}  // namespace caustic::cli
