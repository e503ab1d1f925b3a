#include "cli/post_command.h"

#include <CLI/CLI.hpp>

#include <spdlog/spdlog.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "caustic/core/io/json_file.h"
#include "caustic/core/io/user_files.h"
#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/machine_config.h"
#include "caustic/pipeline/plan_files.h"
#include "caustic/planner/toolpath_io.h"
#include "caustic/postproc/program_io.h"
#include "caustic/postproc/program_reader.h"
#include "cli/estimate_command.h"

namespace caustic::cli {
namespace {

struct Plan {
    nlohmann::json json;  // plan.json as read
    planner::Toolpath toolpath;
    std::optional<planner::Stock> stock;          // as plan.json records it
    std::optional<planner::Point3> touch_off_mm;  // where every tool sets its Z origin
};

// plan.json is written last by `caustic plan`: without it the plan is incomplete.
Plan readPlan(const std::filesystem::path& dir) {
    const std::filesystem::path json_path = dir / "plan.json";
    std::error_code ec;
    if (!std::filesystem::exists(std::filesystem::symlink_status(json_path, ec)))
        throw InputError(dir.string() + ": no plan.json (not a plan directory, or an incomplete plan)");
    Plan plan;
    plan.json = readJsonObjectFile(json_path, "a plan");
    const nlohmann::json& j = plan.json;
    std::vector<std::string> files;
    try {
        for (const auto& f : j.at("toolpaths")) files.push_back(f.get<std::string>());
        if (j.contains("stock")) {
            const auto& s = j.at("stock");
            planner::Stock st;
            st.name = s.at("name").get<std::string>();
            const auto size = s.at("size_mm").get<std::vector<double>>();
            const auto table = s.at("table_mm").get<std::vector<double>>();
            if (size.size() != 3 || table.size() != 3)
                throw InputError(json_path.string() + ": stock size_mm and table_mm need 3 numbers");
            st.size_x_mm = size[0];
            st.size_y_mm = size[1];
            st.thickness_mm = size[2];
            st.table_x_mm = table[0];
            st.table_y_mm = table[1];
            st.table_z_mm = table[2];
            plan.stock = st;
        }
        if (j.contains("touch_off_mm")) {
            const auto t = j.at("touch_off_mm").get<std::vector<double>>();
            if (t.size() != 3) throw InputError(json_path.string() + ": touch_off_mm needs 3 numbers");
            plan.touch_off_mm = planner::Point3{t[0], t[1], t[2]};
        }
    } catch (const nlohmann::json::exception& e) {
        throw InputError(json_path.string() + ": " + e.what());
    }
    if (files.empty()) throw InputError(json_path.string() + ": lists no toolpaths");
    for (const std::string& f : files) {
        if (std::filesystem::path(f).has_parent_path())
            throw InputError(json_path.string() + ": toolpath '" + f + "' is not a file name");
        planner::Toolpath t = planner::readToolpath(dir / f);
        if (plan.toolpath.passes.empty()) {
            plan.toolpath = std::move(t);
        } else {
            for (auto& p : t.passes) plan.toolpath.passes.push_back(std::move(p));
            plan.toolpath.park_mm = t.park_mm;
        }
    }
    return plan;
}

// The band as posted: below it is a finding about the plan (a warning, recorded), as `caustic
// run` checks it; above it the pass leaves material where no lattice point lies in the band.
void reportBand(const planner::BandMeasure& m, const planner::Band& band) {
    const std::string figures = fmt::format(
        "at most {:.2f} um below the compensated path (band {:.1f}), {:.2f} um above (band {:.1f}); "
        "{:.1f} of {:.1f} mm of line outside the band",
        m.max_below_mm * 1e3, band.below_mm * 1e3, m.max_above_mm * 1e3, band.above_mm * 1e3, m.outside_mm, m.line_mm);
    if (m.max_below_mm > band.below_mm + 1e-9)
        spdlog::warn("the fine pass as posted cuts below its band: {} (recorded in the sidecar)", figures);
    else
        spdlog::info("the fine pass as posted keeps its band below the path: {}", figures);
}

}  // namespace

void addPostCommand(CLI::App& app, PostCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("post", "A plan's toolpaths as a machine program (RML-1 or G-code)");
    sub->add_option("PLANDIR", c.plan_dir, "Plan directory written by `caustic plan` (plan.json and its toolpaths)")
        ->required();
    sub->add_option("-o,--output", c.output,
                    "Program to write: .rml (RML-1) or .nc (G-code); its sidecar goes beside it (.json)")
        ->required();
    sub->add_option("--format", c.format, "rml or gcode (default: from the output's extension)");
    sub->add_option("--machine", c.machine, "Machine file (default: the EGX-600, configs/machines/egx-600.toml)");
    sub->add_option("--stock", c.stock,
                    "Stock file: its place on the table sets the envelope (default: plan.json's stock)");
    sub->add_option("--merge-tolerance-mm", c.options.merge_tolerance_mm,
                    "Merge collinear cut points when the merged cut is above them by at most this (mm); never below")
        ->capture_default_str();
    sub->add_option("--xy-slope-bound", c.options.xy_slope_bound,
                    "Bound on the tip surface's slope: heights are raised by it times the XY rounding shift")
        ->capture_default_str();
    sub->add_option("--spinup-s", c.options.spinup_s, "Dwell after the spindle starts (s)")->capture_default_str();
    sub->add_flag("--compact", c.options.compact,
                  "RML-1: no newline after each command (a byte less per command on the link)");
    sub->add_option("--surface", c.surface,
                    "The design surface the plan was made from, for the band check (default: the one plan.json names)");
    sub->add_flag("--no-band-check", c.no_band_check,
                  "Do not measure the lattice fine pass's band on the program (no surface needed)");
    sub->footer(
        "The lattice fine pass's band is measured on the program as read back, against the compensated tip path "
        "recomputed from the design surface, and recorded in the sidecar (passes[].band).\n"
        "Exit status: 0 when the program is written, also when its fine pass cuts below the band (a warning, "
        "recorded: a finding about the plan, not bad input); 2 for bad input (a plan, machine, stock or surface "
        "that cannot be read or is not the one planned, a coordinate outside the envelope), one line on stderr "
        "and nothing written; 1 for an internal error.");
    sub->callback([&selected] { selected = true; });
}

void runPost(const PostCommand& c) {
    // Everything is read and checked before anything is written.
    const planner::Machine machine = c.machine ? pipeline::readMachine(*c.machine) : planner::Machine{};
    postproc::Language lang;
    if (c.format) {
        lang = programLanguage(c.output, c.format);
        std::string ext = c.output.extension().string();
        if (!ext.empty()) {
            postproc::Language by_ext;
            try {
                by_ext = postproc::languageOfFile(c.output);
            } catch (const InputError&) {
                by_ext = lang;
            }
            if (by_ext != lang)
                throw InputError("--format " + *c.format + " but the output " + c.output.string() +
                                 " is named for the other language");
        }
    } else {
        lang = postproc::languageOfFile(c.output);
    }
    const Plan plan = readPlan(c.plan_dir);
    // One program cannot stop for a tool change: a plan that changes tools is a job of one program per tool.
    const std::vector<planner::ToolRun> runs = planner::toolRuns(plan.toolpath);
    if (runs.size() > 1 && !plan.touch_off_mm)
        throw InputError(c.plan_dir.string() + ": the plan changes tools (" + runs[0].tool + ", then " + runs[1].tool +
                         ") but plan.json names no touch-off point, an uncut point of the top face where each tool "
                         "sets its Z origin (re-plan on a stock with room beside the part)");
    std::vector<std::filesystem::path> inputs{c.plan_dir / "plan.json"};
    for (const auto& e : std::filesystem::directory_iterator(c.plan_dir))
        if (e.path().extension() == ".ctp") inputs.push_back(e.path());
    for (const auto& p : {c.machine, c.stock})
        if (p) inputs.push_back(*p);
    // What post writes: the program and its sidecar, or a job's programs, their sidecars and the job's.
    std::vector<std::filesystem::path> outputs{c.output, postproc::metadataPath(c.output)};
    if (runs.size() > 1) {
        outputs = {postproc::jobPath(c.output)};
        for (std::size_t k = 0; k < runs.size(); ++k) {
            const std::filesystem::path program = postproc::jobProgramPath(c.output, k);
            outputs.insert(outputs.end(), {program, postproc::metadataPath(program)});
        }
    }
    checkOutputs(outputs, inputs);
    planner::Stock stock;
    if (c.stock) {
        stock = pipeline::readStock(*c.stock, machine);
    } else if (plan.stock) {
        stock = *plan.stock;
        planner::validate(stock, machine, (c.plan_dir / "plan.json").string() + " stock");
    } else {
        throw InputError((c.plan_dir / "plan.json").string() + ": no stock recorded; give --stock");
    }
    if (!plan.toolpath.machine.empty() && plan.toolpath.machine != machine.name)
        spdlog::warn("the toolpaths were planned for '{}', posting for '{}'", plan.toolpath.machine, machine.name);
    if (runs.size() > 1 && postproc::isJobPath(c.output))
        throw InputError(c.output.string() +
                         ": name the program (job.rml or job.nc); its job sidecar is written beside it");
    // The path the band is measured against (the planned stock: the part was clipped to it).
    std::string unchecked;
    const std::optional<pipeline::PlanPath> path =
        c.no_band_check ? std::nullopt
                        : pipeline::recomputePlanPath(c.plan_dir, plan.json, plan.stock ? *plan.stock : stock,
                                                      c.surface, unchecked);
    if (!unchecked.empty()) spdlog::warn("{}", unchecked);

    pipeline::PostedJob job;
    if (runs.size() > 1)
        job = pipeline::postJob(plan.toolpath, machine, stock, lang, *plan.touch_off_mm, c.output, c.options);
    else
        job.programs.push_back(pipeline::post(plan.toolpath, machine, stock, lang, c.options));
    if (path) {
        const pipeline::BandReference ref{&path->compensated, &path->between, path->axis, path->band};
        for (pipeline::PostedProgram& p : job.programs)
            if (const auto m = pipeline::recordFineBand(p, ref)) reportBand(*m, path->band);
    }
    if (runs.size() > 1)
        pipeline::writePostedJob(c.output, job);
    else
        pipeline::writePostedProgram(c.output, job.programs.front());
}

}  // namespace caustic::cli
