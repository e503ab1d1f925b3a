#include "cli/post_command.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "caustic/core/util/error.h"
#include "caustic/planner/toolpath_io.h"
#include "caustic/postproc/gcode_writer.h"
#include "caustic/postproc/program_estimate.h"
#include "caustic/postproc/program_io.h"
#include "caustic/postproc/program_reader.h"
#include "caustic/postproc/rml1_writer.h"
#include "cli/estimate_command.h"
#include "cli/machine_config.h"

namespace caustic::cli {
namespace {

struct Plan {
    planner::Toolpath toolpath;
    std::optional<planner::Stock> stock;  // as plan.json records it
};

// plan.json is written last by `caustic plan`: without it the plan is incomplete.
Plan readPlan(const std::filesystem::path& dir) {
    const std::filesystem::path json_path = dir / "plan.json";
    std::ifstream in(json_path, std::ios::binary);
    if (!in) throw InputError(dir.string() + ": no plan.json (not a plan directory, or an incomplete plan)");
    Plan plan;
    std::vector<std::string> files;
    try {
        const nlohmann::json j = nlohmann::json::parse(in);
        for (const auto& f : j.at("toolpaths")) files.push_back(f.get<std::string>());
        if (j.contains("stock")) {
            const auto& s = j.at("stock");
            planner::Stock st;
            st.name = s.at("name").get<std::string>();
            const auto size = s.at("size_mm").get<std::vector<double>>();
            const auto table = s.at("table_mm").get<std::vector<double>>();
            if (size.size() != 3 || table.size() != 3) throw InputError(json_path.string() + ": stock size_mm and table_mm need 3 numbers");
            st.size_x_mm = size[0];
            st.size_y_mm = size[1];
            st.thickness_mm = size[2];
            st.table_x_mm = table[0];
            st.table_y_mm = table[1];
            st.table_z_mm = table[2];
            plan.stock = st;
        }
    } catch (const nlohmann::json::exception& e) {
        throw InputError(json_path.string() + ": " + e.what());
    }
    if (files.empty()) throw InputError(json_path.string() + ": lists no toolpaths");
    for (const std::string& f : files) {
        if (std::filesystem::path(f).has_parent_path()) throw InputError(json_path.string() + ": toolpath '" + f + "' is not a file name");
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

std::string hm(double s) {
    const long t = std::lround(s);
    return std::to_string(t / 3600) + " h " + std::to_string((t / 60) % 60) + " min";
}

}  // namespace

void addPostCommand(CLI::App& app, PostCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("post", "A plan's toolpaths as a machine program (RML-1 or G-code)");
    sub->add_option("PLANDIR", c.plan_dir, "Plan directory written by `caustic plan` (plan.json and its toolpaths)")
        ->required();
    sub->add_option("-o,--output", c.output, "Program to write: .rml (RML-1) or .nc (G-code); its sidecar goes beside it (.json)")
        ->required();
    sub->add_option("--format", c.format, "rml or gcode (default: from the output's extension)");
    sub->add_option("--machine", c.machine, "Machine file (default: the EGX-600, configs/machines/egx-600.toml)");
    sub->add_option("--stock", c.stock, "Stock file: its place on the table sets the envelope (default: plan.json's stock)");
    sub->add_option("--merge-tolerance-mm", c.merge_tolerance_mm,
                    "Merge collinear cut points when the merged cut is above them by at most this (mm); never below")
        ->capture_default_str();
    sub->add_option("--xy-slope-bound", c.xy_slope_bound,
                    "Bound on the tip surface's slope: heights are raised by it times the XY rounding shift")
        ->capture_default_str();
    sub->add_option("--spinup-s", c.spinup_s, "Dwell after the spindle starts (s)")->capture_default_str();
    sub->add_flag("--compact", c.compact, "RML-1: no newline after each command (a byte less per command on the link)");
    sub->callback([&selected] { selected = true; });
}

void runPost(const PostCommand& c) {
    // Everything is read and checked before anything is written.
    const planner::Machine machine = c.machine ? readMachine(*c.machine) : planner::Machine{};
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
                throw InputError("--format " + *c.format + " but the output " + c.output.string() + " is named for the other language");
        }
    } else {
        lang = postproc::languageOfFile(c.output);
    }
    const Plan plan = readPlan(c.plan_dir);
    planner::Stock stock;
    if (c.stock) {
        stock = readStock(*c.stock, machine);
    } else if (plan.stock) {
        stock = *plan.stock;
        planner::validate(stock, machine, (c.plan_dir / "plan.json").string() + " stock");
    } else {
        throw InputError((c.plan_dir / "plan.json").string() + ": no stock recorded; give --stock");
    }
    if (!plan.toolpath.machine.empty() && plan.toolpath.machine != machine.name)
        spdlog::warn("the toolpaths were planned for '{}', posting for '{}'", plan.toolpath.machine, machine.name);

    writePostedProgram(c.output, postToolpath(plan.toolpath, machine, stock, lang, c));
}

PostedProgram postToolpath(const planner::Toolpath& toolpath, const planner::Machine& machine,
                           const planner::Stock& stock, postproc::Language lang, const PostCommand& c) {
    postproc::PostOptions o;
    o.machine = machine;
    o.envelope_mm = postproc::envelopeInWorkFrame(machine, stock);
    o.merge_tolerance_mm = c.merge_tolerance_mm;
    o.xy_slope_bound = c.xy_slope_bound;
    o.spindle_spinup_s = c.spinup_s;
    o.newline_after_command = !c.compact;
    postproc::Program program =
        lang == postproc::Language::Rml1 ? postproc::writeRml1(toolpath, o) : postproc::writeGcode(toolpath, o);

    // Read the program back as a machine would, and time it.
    postproc::ReadOptions ro;
    ro.machine = machine;
    postproc::ParsedProgram parsed = postproc::parseProgram(lang, program.text, ro);
    if (!parsed.errors.empty())
        throw std::runtime_error("the posted program does not parse: " + parsed.errors.front().describe());
    parsed.program.passes = program.passes;
    const postproc::ProgramEstimate e = postproc::estimateProgram(parsed, machine);
    program.estimated_s = e.time_s;
    for (std::size_t k = 0; k < program.passes.size(); ++k) program.passes[k].estimated_s = e.passes[k].time_s;
    return PostedProgram{std::move(program), std::move(parsed), e};
}

void writePostedProgram(const std::filesystem::path& path, const PostedProgram& posted) {
    const postproc::Program& program = posted.program;
    const postproc::ProgramEstimate& e = posted.estimate;
    postproc::writeProgramFiles(path, program);
    const auto& q = program.quantisation;
    spdlog::info("wrote {}: {} bytes, {} commands; {} points rounded (XY within {:.4f} mm, heights raised by at most "
                 "{:.4f} mm, {:.4f} on average), {} merged",
                 path.string(), program.text.size(), program.commands.size(), q.points, q.max_xy_error_mm,
                 q.max_z_raise_mm, q.mean_z_raise_mm, q.merged_points);
    for (std::size_t k = 0; k < program.passes.size(); ++k) {
        const auto& p = e.passes[k];
        spdlog::info("pass '{}': {}, {:.1f} m cut, needs {:.0f} B/s (peak {:.0f}) of the link's {:.0f}", p.name,
                     hm(p.time_s), p.cut_mm / 1000.0, p.link_bytes_s, p.peak_link_bytes_s, e.link_capacity_bytes_s);
        if (!p.link_keeps_up)
            spdlog::warn("pass '{}': the link cannot keep up with the feed; with it counted the pass takes {}", p.name,
                         hm(p.link_limited_time_s));
    }
    spdlog::info("total: {} ({} with the link counted)", hm(e.time_s), hm(e.link_limited_time_s));
}

}  // namespace caustic::cli
