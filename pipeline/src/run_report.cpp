#include "caustic/pipeline/run_report.h"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <optional>

#include "caustic/core/util/format.h"
#include "caustic/pipeline/run.h"
#include "caustic/report/wave_check_section.h"

namespace caustic::pipeline {
namespace {

using report::HtmlFigures;
using report::HtmlParagraph;
using report::HtmlRow;
using report::HtmlSection;
using report::HtmlTable;

constexpr int kWallPx = 300;  // the wall pictures' shown width

std::string psnrText(double db) { return std::isfinite(db) ? fixed(db, 2) + " dB" : std::string("inf"); }

HtmlSection decompositionSection(const RunOutcome& o) {
    const DesignOutcome& d = o.design;
    const DesignMetrics& m = d.metrics;
    const std::size_t kernels = d.decomposition.mixture.gaussians.size();
    HtmlSection s{"decomposition", "Target and mixture", {}};
    s.blocks.push_back(HtmlFigures{{
        {"report/target.png",
         fmt::format("The target: {} x {} pixels, {:.1f} x {:.1f} mm on the wall.", d.target.image.width,
                     d.target.image.height, d.target.width_mm, d.target.height_mm),
         kWallPx},
        {"design/mixture-ellipses.png", fmt::format("The {} kernels at one standard deviation.", kernels), kWallPx},
        {"design/mixture-render.png",
         fmt::format("The mixture's light: PSNR {:.2f} dB, SSIM {:.3f} against the target.",
                     std::isfinite(m.mixture_vs_target.psnr_db) ? m.mixture_vs_target.psnr_db : INFINITY,
                     m.mixture_vs_target.ssim),
         kWallPx},
    }});
    s.blocks.push_back(HtmlFigures{{{"report/em.svg",
                                     "The EM's log-likelihood per iteration (the last point: the final kernels); it "
                                     "never decreases.",
                                     0},
                                    {"report/anneal.svg",
                                     fmt::format("The annealing's energy per sweep ({} of {} swaps kept).",
                                                 d.assembly.anneal.accepted, d.assembly.anneal.proposals),
                                     0}}});
    return s;
}

HtmlSection surfaceSection(const RunOutcome& o) {
    const Assembly& a = o.design.assembly;
    const Surface& surface = a.surface;
    HtmlSection s{"surface", "The surface", {}};
    s.blocks.push_back(HtmlFigures{{
        {"report/relief.png", "The milled face as a shaded relief (light from the upper left), optics frame, +y up.",
         400},
        {"report/heightmap.png",
         fmt::format("Glass thickness T: {:.2f} to {:.2f} mm.", o.thickness_min_mm, o.thickness_max_mm), 400},
        {"report/heightmap-scale.svg", "T (mm)", 0},
    }});
    s.blocks.push_back(HtmlParagraph{fmt::format(
        "{} x {} samples of {} mm; relief {:.3f} mm deep on {:.2f} mm of base; steepest slope {:.2f}. Files: "
        "design/surface.pfm (+ .json, .png), design/surface.{}.",
        surface.nx, surface.ny, surface.pixel_mm, a.depth_range_mm, surface.base_thickness_mm, a.steepest_slope,
        o.job.design.mesh_format)});
    return s;
}

// "450, 550, 650"
std::string joined(const std::vector<double>& v) {
    std::string s;
    for (double x : v) {
        if (!s.empty()) s += ", ";
        s += general(x);
    }
    return s;
}

// What the traced as-milled face is, in words.
std::string milledFaceText(const RunOutcome& o) {
    const AsMilledFace& f = o.milled_face;
    if (!f.swept) return fmt::format("the dry run's stock at {} mm, back in the optics frame", general(f.pixel_mm));
    return fmt::format("the cutter swept exactly along the simulated mill's moves, at {} mm, its Z continuous",
                       general(f.pixel_mm));
}

HtmlSection causticSection(const RunOutcome& o) {
    const DesignMetrics& m = o.design.metrics;
    HtmlSection s{"caustic", "The caustic: target, ideal surface, as milled; collimated and under the job's light", {}};
    s.blocks.push_back(HtmlFigures{{
        {"report/target.png", "The target.", kWallPx},
        {"design/caustic.png",
         fmt::format("The designed surface's caustic: SSIM {:.3f} against the target, {:.3f} against the mixture.",
                     m.caustic_vs_target.ssim, m.caustic_vs_mixture.ssim),
         kWallPx},
        {"report/milled-caustic.png",
         fmt::format("As milled ({}): SSIM {:.3f} against the target, {:.3f} against the ideal caustic.",
                     milledFaceText(o), o.milled_vs_target.ssim, o.milled_vs_ideal.ssim),
         kWallPx},
    }});
    const SourceWalls& u = o.under_source;
    const std::string light = sourceLabel(u.source_deg);
    s.blocks.push_back(HtmlFigures{{
        {"report/source-caustic.png",
         fmt::format("The designed surface {}: SSIM {:.3f} against the target.", light, u.designed_vs_target.ssim),
         kWallPx},
        {"report/source-milled-caustic.png",
         fmt::format("As milled, {}: SSIM {:.3f} against the target.", light, u.milled_vs_target.ssim), kWallPx},
    }});
    return s;
}

HtmlSection waveSection(const RunOutcome& o) {
    HtmlSection s =
        report::waveCheckSection(*o.wave, "report/wave", o.design.assembly.surface.reflective, kContinuousZLabel)
            .section;
    s.blocks.insert(s.blocks.begin() + 1,
                    HtmlParagraph{fmt::format(
                        "Each patch's as-milled face is the cutter swept exactly along the simulated mill's moves at "
                        "{} mm, its Z in the machine file's {} mm steps (UNVERIFIED for the EGX-600: the coupon "
                        "settles it), on {} nm. Those steps, a few wavelengths of delay on treads of 10 to 20 um, are "
                        "a grating: the ray-traced walls above use a continuous Z; this check sees them, and shows the "
                        "same cut with a continuous Z beside it (what it keeps if the machine's Z is finer than its "
                        "file says).",
                        general(o.job.design.wave_face_pixel_mm), general(o.job.machine.mechanical_step_z_mm),
                        joined(o.job.design.wave_wavelengths_nm))});
    return s;
}

HtmlSection focusSection(const RunOutcome& o) {
    HtmlSection s{"focus", "In and out of focus (the paper's Figure 13)", {}};
    HtmlFigures strip;
    for (const FocusPoint& f : o.focus)
        strip.images.push_back(
            {f.picture, fmt::format("{:.1f} D = {:.0f} mm: SSIM {:.3f}", f.factor, f.distance_mm, f.vs_target.ssim),
             220});
    s.blocks.push_back(strip);
    s.blocks.push_back(
        HtmlFigures{{{"report/focus.svg", "Agreement with the target against the wall's distance.", 0}}});
    return s;
}

HtmlSection metricsSection(const RunOutcome& o) {
    const DesignMetrics& m = o.design.metrics;
    const Assembly& a = o.design.assembly;
    const planner::Plan& plan = o.mill.plan;
    HtmlSection s{"metrics", "Metrics", {}};
    HtmlTable t{{"quantity", "value"}, {}};
    auto row = [&](std::string k, std::string v) { t.rows.push_back({{std::move(k), std::move(v)}}); };
    row("mixture vs target: PSNR / SSIM",
        psnrText(m.mixture_vs_target.psnr_db) + " / " + fixed(m.mixture_vs_target.ssim, 3));
    row("caustic vs target: PSNR / SSIM",
        psnrText(m.caustic_vs_target.psnr_db) + " / " + fixed(m.caustic_vs_target.ssim, 3));
    row("caustic vs mixture: SSIM", fixed(m.caustic_vs_mixture.ssim, 3));
    row("as milled vs target: PSNR / SSIM",
        psnrText(o.milled_vs_target.psnr_db) + " / " + fixed(o.milled_vs_target.ssim, 3));
    row("as milled vs ideal caustic: SSIM", fixed(o.milled_vs_ideal.ssim, 3));
    const SourceWalls& u = o.under_source;
    const std::string light = sourceLabel(u.source_deg);
    row("caustic " + light + " vs target: PSNR / SSIM",
        psnrText(u.designed_vs_target.psnr_db) + " / " + fixed(u.designed_vs_target.ssim, 3));
    row("as milled " + light + " vs target: PSNR / SSIM",
        psnrText(u.milled_vs_target.psnr_db) + " / " + fixed(u.milled_vs_target.ssim, 3));
    row("light inside the target", fixed(100.0 * m.caustic_flux_inside_fraction, 2) + " %");
    row("total internal reflection", fixed(100.0 * m.total_internal_reflection_fraction, 3) + " %");
    row("relief depth", fixed(a.depth_range_mm, 3) + " mm");
    row("thickness", fixed(o.thickness_min_mm, 2) + " to " + fixed(o.thickness_max_mm, 2) + " mm");
    row("steepest slope", fixed(a.steepest_slope, 3));
    row("border step after levelling (RMS)", fixed(a.border_step_mm, 4) + " mm");
    row("mesh: triangles, largest gap",
        std::to_string(o.mesh.triangles) + ", " + fixed(o.mesh.max_deviation_mm, 4) + " mm");
    row("photons per picture", std::to_string(m.photons));
    for (std::size_t k = 0; k < plan.figures.size(); ++k)
        row("simulated " + plan.toolpath.passes[k].name + " pass: gouge / residual max",
            fixed(plan.figures[k].max_gouge_mm, 6) + " / " + fixed(plan.figures[k].max_residual_mm, 4) + " mm");
    s.blocks.push_back(t);
    return s;
}

// Where a plan pass is in the posted programs: (program, pass), or none.
std::optional<std::pair<std::size_t, std::size_t>> postedPass(const PostedJob& posted, const std::string& name) {
    for (std::size_t p = 0; p < posted.programs.size(); ++p) {
        const auto& passes = posted.programs[p].estimate.passes;
        for (std::size_t k = 0; k < passes.size(); ++k)
            if (passes[k].name == name) return std::pair{p, k};
    }
    return std::nullopt;
}

double sumOf(const PostedJob& posted, double postproc::ProgramEstimate::*field) {
    double s = 0.0;
    for (const PostedProgram& p : posted.programs) s += p.estimate.*field;
    return s;
}

// The time table: each pass (with its tool for a job), each program of a job and the
// change between them, the total.
HtmlTable timeTable(const RunOutcome& o) {
    const planner::Plan& plan = o.mill.plan;
    const PostedJob& rml = o.mill.rml;
    const PostedJob& gcode = o.mill.gcode;
    const bool job = !o.mill.rml_job_file.empty();
    HtmlTable t{
        {"pass", "moves", "cut (m)", "planner estimate", "RML-1 program", "G-code program", "with the link (RML-1)"},
        {}};
    if (job) t.header.insert(t.header.begin() + 1, "tool");
    auto add = [&](std::vector<std::string> cells, const std::string& tool) {
        if (job) cells.insert(cells.begin() + 1, tool);
        t.rows.push_back({std::move(cells)});
    };
    for (std::size_t k = 0; k < plan.estimate.passes.size(); ++k) {
        const auto& pe = plan.estimate.passes[k];
        const auto at = postedPass(rml, pe.name);
        if (!at) continue;
        const auto& re = rml.programs[at->first].estimate.passes[at->second];
        const auto gat = postedPass(gcode, pe.name);
        const double ge = gat ? gcode.programs[gat->first].estimate.passes[gat->second].time_s : std::nan("");
        add({pe.name, std::to_string(re.moves), fixed(re.cut_mm / 1000.0, 1), hms(pe.time_s), hms(re.time_s), hms(ge),
             hms(re.link_limited_time_s)},
            job ? rml.job.programs[at->first].tool : "");
    }
    if (job) {
        for (std::size_t p = 0; p < rml.programs.size(); ++p) {
            const postproc::JobProgram& jp = rml.job.programs[p];
            if (p > 0) add({"tool change", "", "", "the operator's", "not timed", "not timed", ""}, "");
            double planned = 0.0;
            for (const auto& pe : plan.estimate.passes)
                if (const auto at = postedPass(rml, pe.name); at && at->first == p) planned += pe.time_s;
            const postproc::ProgramEstimate& re = rml.programs[p].estimate;
            add({"program " + std::to_string(p + 1) + " (" + o.mill.rml_files[p] + ", " + o.mill.gcode_files[p] + ")",
                 "", fixed(re.cut_mm / 1000.0, 1), hms(planned), hms(re.time_s), hms(gcode.programs[p].estimate.time_s),
                 hms(re.link_limited_time_s)},
                jp.tool);
        }
    }
    add({"total", "", fixed(sumOf(rml, &postproc::ProgramEstimate::cut_mm) / 1000.0, 1), hms(plan.estimate.time_s),
         hms(sumOf(rml, &postproc::ProgramEstimate::time_s)), hms(sumOf(gcode, &postproc::ProgramEstimate::time_s)),
         hms(sumOf(rml, &postproc::ProgramEstimate::link_limited_time_s))},
        "");
    return t;
}

// "job.rml (RML-1, N bytes, M commands)" for each program of a language.
std::string programsText(const PostedJob& posted, const std::vector<std::string>& files, const char* language) {
    std::string text;
    for (std::size_t k = 0; k < posted.programs.size(); ++k) {
        const postproc::Program& p = posted.programs[k].program;
        if (k) text += ", ";
        text += fmt::format("{} ({}, {}{} bytes, {} commands)", files[k], language,
                            posted.job.programs.empty() ? "" : "'" + posted.job.programs[k].tool + "', ", p.text.size(),
                            p.commands.size());
    }
    return text;
}

HtmlSection toolpathSection(const RunOutcome& o) {
    const planner::Plan& plan = o.mill.plan;
    const MillOutcome& m = o.mill;
    const bool job = !m.rml_job_file.empty();
    const planner::Machine& machine = o.job.machine;
    HtmlSection s{"toolpaths", "Toolpaths, programs and time", {}};
    HtmlFigures previews;
    for (const auto& pass : plan.toolpath.passes)
        previews.images.push_back({"plan/" + pass.name + ".png",
                                   fmt::format("The stock after the {} pass ({} mm stepover along {}), as the "
                                               "planner's removal simulation mills it, machine frame, +Y up.",
                                               pass.name, pass.stepover_mm, std::string(1, pass.raster_axis)),
                                   360});
    previews.images.push_back({"report/milled-relief.png",
                               fmt::format("The as-milled face ({}) in the optics frame.", milledFaceText(o)), 360});
    s.blocks.push_back(previews);
    const double simulated_s = dryRunTotals(o.dry_run).simulated_time_s;
    s.blocks.push_back(HtmlParagraph{fmt::format(
        "Time per pass (h:mm:ss). The trapezoidal model uses the machine file's acceleration ({} mm/s^2) "
        "and junction deviation ({} mm), unverified for the {}. The dry run on the simulated mill took "
        "{} of simulated time (link and machine){}.",
        machine.acceleration_mm_s2, machine.junction_deviation_mm, machine.name, hms(simulated_s),
        job ? ", both programs in order on one stock, each with its own tool, the tool change not timed" : "")});
    s.blocks.push_back(timeTable(o));
    if (job) {
        const planner::Point3& t = m.rml.job.touch_off_mm;
        std::string change = fmt::format(
            "The tool change: neither the {} nor grbl changes tools, so `caustic send` stops between the programs "
            "(the tool raised, the spindle off, parked) and waits for the operator, who types the touch-off point "
            "back (or sends SIGUSR2). ",
            machine.name);
        for (std::size_t k = 1; k < m.rml.programs.size(); ++k) {
            std::string step = postproc::changeInstruction(m.rml.job, k);
            step[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(step[0])));
            change += step + ". ";
        }
        change += fmt::format(
            "The touch-off point X {} Y {} lies outside every pass's reach (each cutter's shank beyond its moves), "
            "so the top face there is uncut when each tool's Z origin is set on it: the second tool's zero is the "
            "first's.",
            fixed(t.x_mm, 3), fixed(t.y_mm, 3));
        s.blocks.push_back(HtmlParagraph{change});
    }
    HtmlTable link{
        {"pass", "bytes", "needs on average (B/s)", "needs at its peak (B/s)", "the link carries (B/s)", "keeps up"},
        {}};
    for (std::size_t k = 0; k < m.rml.programs.size(); ++k) {
        const postproc::ProgramEstimate& re = m.rml.programs[k].estimate;
        for (const auto& p : re.passes)
            link.rows.push_back(
                {{job ? m.rml_files[k] + ": " + p.name : p.name, fixed(p.bytes, 0), fixed(p.link_bytes_s, 0),
                  fixed(p.peak_link_bytes_s, 0), fixed(re.link_capacity_bytes_s, 0), p.link_keeps_up ? "yes" : "NO"},
                 !p.link_keeps_up});
    }
    std::string checked;
    for (std::size_t k = 0; k < m.rml_files.size(); ++k) checked += (k ? ", " : "") + m.rml_files[k];
    s.blocks.push_back(HtmlParagraph{fmt::format("The link-rate check of {} at {} baud, {} bits a byte:", checked,
                                                 machine.baud_rate, machine.frame_bits)});
    s.blocks.push_back(link);
    if (!job) {
        s.blocks.push_back(HtmlParagraph{fmt::format("Programs: {} and {}, each with its sidecar; toolpaths in plan/.",
                                                     programsText(m.rml, m.rml_files, "RML-1"),
                                                     programsText(m.gcode, m.gcode_files, "G-code"))});
    } else {
        s.blocks.push_back(HtmlParagraph{fmt::format(
            "Programs: a job of one program per tool in each language, in order: {}, with the job {}; and {}, with the "
            "job {}. Each program has its sidecar; `caustic send`, `estimate` and `dry-run` take the job. Toolpaths "
            "in plan/.",
            programsText(m.rml, m.rml_files, "RML-1"), m.rml_job_file, programsText(m.gcode, m.gcode_files, "G-code"),
            m.gcode_job_file)});
    }
    return s;
}

RunCheck envelopeCheck(const RunOutcome& o) {
    const planner::Box3& b = o.tip_table_mm;
    const planner::Machine& m = o.job.machine;
    constexpr double eps = 1e-9;
    const bool inside = !b.empty && b.lo.x_mm >= -eps && b.lo.y_mm >= -eps && b.lo.z_mm >= -eps &&
                        b.hi.x_mm <= m.envelope_x_mm + eps && b.hi.y_mm <= m.envelope_y_mm + eps &&
                        b.hi.z_mm <= m.envelope_z_mm + eps;
    return {"inside the envelope", inside,
            fmt::format("{}: the tip (park position and every move's end) spans x {:.2f}..{:.2f}, y {:.2f}..{:.2f}, "
                        "z {:.2f}..{:.2f} mm on the table; the envelope is 0..{} x 0..{} x 0..{} mm",
                        inside ? "yes" : "NO", b.lo.x_mm, b.hi.x_mm, b.lo.y_mm, b.hi.y_mm, b.lo.z_mm, b.hi.z_mm,
                        m.envelope_x_mm, m.envelope_y_mm, m.envelope_z_mm)};
}

}  // namespace

std::vector<RunCheck> runChecks(const RunOutcome& o) {
    const planner::Machine& machine = o.job.machine;
    const double depth = o.design.assembly.depth_range_mm;
    const auto& figures = o.mill.plan.figures;
    std::vector<RunCheck> checks;
    checks.push_back({"lens fits the stock", !o.stock_thickened,
                      o.stock_thickened
                          ? fmt::format("NO: {:.2f} mm in the job's {:.0f} mm stock; planned on {:.0f} mm "
                                        "(stock.toml)",
                                        o.thickness_max_mm, o.job.stock.thickness_mm, o.stock.thickness_mm)
                          : fmt::format("yes: {:.2f} mm in {:.0f} mm", o.thickness_max_mm, o.stock.thickness_mm)});
    const bool deep = !(depth < kTooFlatSteps * machine.resolution_mm);
    checks.push_back({"deep enough to mill", deep,
                      fmt::format("{}: {:.3f} mm of relief, {:.0f} steps of {} mm", deep ? "yes" : "NO", depth,
                                  depth / machine.resolution_mm, machine.resolution_mm)});
    checks.push_back(envelopeCheck(o));
    bool link_ok = true;
    for (const PostedProgram& program : o.mill.rml.programs)
        for (const auto& p : program.estimate.passes) link_ok = link_ok && p.link_keeps_up;
    checks.push_back({"the link keeps up", link_ok, link_ok ? "yes, every pass" : "NO (see the link-rate check)"});
    if (o.mill.rml_band && o.mill.gcode_band) {
        // The programs read back: never more below the compensated path than the band.
        const double below = std::max(o.mill.rml_band->max_below_mm, o.mill.gcode_band->max_below_mm);
        const bool kept = below <= o.mill.plan_options.band.below_mm + 1e-9;
        checks.push_back({"the programs keep the fine pass's band", kept,
                          fmt::format("{}: read back, at most {:.2f} um below the compensated path (band {:.1f}), "
                                      "{:.1f} um above",
                                      kept ? "yes" : "NO", below * 1e3, o.mill.plan_options.band.below_mm * 1e3,
                                      std::max(o.mill.rml_band->max_above_mm, o.mill.gcode_band->max_above_mm) * 1e3)});
    }
    // How far below its target a pass may cut: the lattice fine pass its band's, the others nothing.
    auto allowed = [&](std::size_t k) {
        const planner::Plan& plan = o.mill.plan;
        return plan.lattice && plan.toolpath.passes[k].name == "fine" ? o.mill.plan_options.band.below_mm + 1e-6 : 1e-6;
    };
    if (o.mill.rml_job_file.empty() || figures.empty()) {
        const bool no_gouge = figures.empty() || figures.back().max_gouge_mm <= allowed(figures.size() - 1);
        checks.push_back({"no gouge in the simulation", no_gouge,
                          figures.empty() ? "not simulated"
                                          : fmt::format("{}: deepest cut below the target {:.2e} mm (allowed {:.0e})",
                                                        no_gouge ? "yes" : "NO", figures.back().max_gouge_mm,
                                                        allowed(figures.size() - 1))});
    } else {
        // A job: every pass against its own target (surface + allowance for the rough and the rest).
        bool no_gouge = true;
        std::string each;
        for (std::size_t k = 0; k < figures.size(); ++k) {
            no_gouge = no_gouge && figures[k].max_gouge_mm <= allowed(k);
            each += fmt::format("{}{} {:.2e} mm", k ? ", " : "", o.mill.plan.toolpath.passes[k].name,
                                figures[k].max_gouge_mm);
        }
        checks.push_back({"no gouge in the simulation", no_gouge,
                          fmt::format("{}: deepest cut below each pass's target: {}", no_gouge ? "yes" : "NO", each)});
    }
    return checks;
}

report::HtmlReport runReportPage(const RunOutcome& o) {
    const DesignOutcome& d = o.design;
    const Surface& surface = d.assembly.surface;
    const RunJob& job = o.job;
    report::HtmlReport page;
    page.title = "caustic run: " + job.image.filename().string();
    page.subtitle = fmt::format(
        "{} kernels, {} x {} patches of {} mm ({:.1f} x {:.1f} mm lens), D = {:.0f} mm, index {:.3f}; {} with the {}, "
        "from {}. Job: {}.",
        d.decomposition.mixture.gaussians.size(), d.assembly.grid.cols, d.assembly.grid.rows,
        job.design.assembly.patch_mm, surface.widthMm(), surface.heightMm(), job.design.assembly.optics.distance_mm,
        surface.ior, job.machine.name,
        o.mill.rml_job_file.empty() || !job.rough_tool ? job.tool.name
                                                       : job.rough_tool->name + " then the " + job.tool.name,
        o.stock.name,
        job.job_file ? job.job_file->string() : std::string("the built-in defaults (configs/jobs/paper.toml)"));
    page.warnings = o.warnings;
    page.sections = {decompositionSection(o), surfaceSection(o), causticSection(o)};
    if (o.wave) page.sections.push_back(waveSection(o));
    page.sections.insert(page.sections.end(), {focusSection(o), metricsSection(o), toolpathSection(o)});
    HtmlSection checks{"checks", "Checks", {}};
    HtmlTable t{{"check", "result"}, {}};
    for (const RunCheck& c : runChecks(o)) t.rows.push_back({{c.name, c.detail}, !c.pass});
    checks.blocks.push_back(t);
    page.sections.push_back(checks);
    std::string timing;
    for (const StepTime& st : o.steps) timing += fmt::format("{} {:.1f} s; ", st.name, st.seconds);
    page.footer = fmt::format("caustic run: {}total {:.1f} s, peak memory {:.0f} MB. Machine-readable: run.json.",
                              timing, o.seconds, peakRssMb());
    return page;
}

}  // namespace caustic::pipeline
