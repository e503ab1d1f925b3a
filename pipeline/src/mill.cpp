#include "caustic/pipeline/mill.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <stdexcept>

#include "caustic/postproc/band_check.h"
#include "caustic/postproc/gcode_writer.h"
#include "caustic/postproc/post_options.h"
#include "caustic/postproc/program_io.h"
#include "caustic/postproc/rml1_writer.h"

namespace caustic::pipeline {
namespace {

std::string hm(double s) {
    const long t = std::lround(s);
    return std::to_string(t / 3600) + " h " + std::to_string((t / 60) % 60) + " min";
}

}  // namespace

std::optional<planner::BandMeasure> fineBand(const PostedProgram& program, const BandReference& ref) {
    for (const postproc::ProgramPass& pass : program.program.passes)
        if (pass.name == "fine")
            return postproc::measureProgramBand(program.parsed, pass, *ref.compensated, ref.axis, ref.band,
                                                ref.between);
    return std::nullopt;
}

std::optional<planner::BandMeasure> recordFineBand(PostedProgram& program, const BandReference& ref) {
    const std::optional<planner::BandMeasure> m = fineBand(program, ref);
    if (m)
        for (postproc::ProgramPass& pass : program.program.passes)
            if (pass.name == "fine") pass.band = postproc::PassBand{ref.band, *m};
    return m;
}

std::optional<BandReference> planBandReference(const planner::Plan& plan, const planner::PlanOptions& options) {
    if (!plan.lattice) return std::nullopt;
    return BandReference{&plan.compensated, &plan.compensated_between, plan.toolpath.passes.back().raster_axis,
                         options.band};
}

std::optional<planner::BandMeasure> programBand(const planner::Plan& plan, const planner::PlanOptions& options,
                                                const PostedJob& posted) {
    const std::optional<BandReference> ref = planBandReference(plan, options);
    if (!ref || posted.programs.empty()) return std::nullopt;
    return fineBand(posted.programs.back(), *ref);
}

PostedProgram post(const planner::Toolpath& toolpath, const planner::Machine& machine, const planner::Stock& stock,
                   postproc::Language lang, const PostOptions& options) {
    postproc::PostOptions o;
    o.machine = machine;
    o.envelope_mm = postproc::envelopeInWorkFrame(machine, stock);
    o.merge_tolerance_mm = options.merge_tolerance_mm;
    o.xy_slope_bound = options.xy_slope_bound;
    o.spindle_spinup_s = options.spinup_s;
    o.newline_after_command = !options.compact;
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
    spdlog::info(
        "wrote {}: {} bytes, {} commands; {} points rounded (XY within {:.4f} mm, heights raised by at most "
        "{:.4f} mm, {:.4f} on average), {} merged",
        path.string(), program.text.size(), program.commands.size(), q.points, q.max_xy_error_mm, q.max_z_raise_mm,
        q.mean_z_raise_mm, q.merged_points);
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

PostedJob postJob(const planner::Toolpath& toolpath, const planner::Machine& machine, const planner::Stock& stock,
                  postproc::Language lang, const planner::Point3& touch_off_mm, const std::filesystem::path& output,
                  const PostOptions& options) {
    PostedJob out;
    out.job.language = lang;
    out.job.machine = toolpath.machine.empty() ? machine.name : toolpath.machine;
    out.job.touch_off_mm = touch_off_mm;
    for (const planner::ToolRun& run : planner::toolRuns(toolpath)) {
        PostedProgram p = post(planner::runToolpath(toolpath, run), machine, stock, lang, options);
        postproc::JobProgram j;
        j.file = postproc::jobProgramPath(output, out.programs.size()).filename().string();
        j.tool = run.tool;
        for (const postproc::ProgramPass& pass : p.program.passes) j.passes.push_back(pass.name);
        j.bytes = p.program.text.size();
        j.estimated_s = p.program.estimated_s;
        out.job.estimated_s += j.estimated_s;
        out.job.programs.push_back(std::move(j));
        out.programs.push_back(std::move(p));
    }
    return out;
}

void writePostedJob(const std::filesystem::path& output, const PostedJob& job) {
    for (std::size_t k = 0; k < job.programs.size(); ++k) {
        const postproc::JobProgram& p = job.job.programs[k];
        spdlog::info("program {} of {}: tool '{}'", k + 1, job.programs.size(), p.tool);
        writePostedProgram(output.parent_path() / p.file, job.programs[k]);
    }
    const std::filesystem::path path = postproc::jobPath(output);
    postproc::writeJobFile(path, job.job);
    for (std::size_t k = 1; k < job.programs.size(); ++k) spdlog::info("{}", postproc::changeInstruction(job.job, k));
    spdlog::info("wrote the job {}: {} programs, {} of machining, tool changes not counted", path.string(),
                 job.programs.size(), hm(job.job.estimated_s));
}

nlohmann::json estimateJson(const std::filesystem::path& program, postproc::Language lang,
                            const postproc::ParsedProgram& parsed, const postproc::ProgramEstimate& e) {
    const double cap = e.link_capacity_bytes_s;
    nlohmann::json j;
    j["program"] = program.string();
    j["language"] = planner::toString(lang);
    j["bytes"] = e.bytes;
    j["commands"] = parsed.program.commands.size();
    j["link_capacity_bytes_s"] = cap;
    j["time_s"] = e.time_s;
    j["distance_mm"] = e.distance_mm;
    j["cut_mm"] = e.cut_mm;
    j["link_limited_time_s"] = e.link_limited_time_s;
    j["passes"] = nlohmann::json::array();
    for (const auto& p : e.passes)
        j["passes"].push_back({{"name", p.name},
                               {"commands", p.commands},
                               {"moves", p.moves},
                               {"time_s", p.time_s},
                               {"distance_mm", p.distance_mm},
                               {"cut_mm", p.cut_mm},
                               {"rapid_mm", p.rapid_mm},
                               {"bytes", p.bytes},
                               {"link_bytes_s", p.link_bytes_s},
                               {"peak_link_bytes_s", p.peak_link_bytes_s},
                               {"link_limited_time_s", p.link_limited_time_s},
                               {"link_keeps_up", p.link_keeps_up}});
    return j;
}

nlohmann::json jobEstimateJson(const std::string& job_file, const postproc::Job& job,
                               std::vector<nlohmann::json> programs) {
    if (programs.size() != job.programs.size()) throw std::logic_error("jobEstimateJson: one estimate per program");
    nlohmann::json out;
    out["job"] = job_file;
    out["language"] = planner::toString(job.language);
    out["programs"] = nlohmann::json::array();
    out["tool_changes"] = nlohmann::json::array();
    double time_s = 0.0, link_limited_s = 0.0;
    for (std::size_t k = 0; k < programs.size(); ++k) {
        if (k > 0)
            out["tool_changes"].push_back(
                {{"before_program", k + 1}, {"operator", postproc::changeInstruction(job, k)}});
        nlohmann::json& j = programs[k];
        j["tool"] = job.programs[k].tool;
        time_s += j.at("time_s").get<double>();
        link_limited_s += j.at("link_limited_time_s").get<double>();
        out["programs"].push_back(std::move(j));
    }
    out["time_s"] = time_s;
    out["link_limited_time_s"] = link_limited_s;
    return out;
}

}  // namespace caustic::pipeline
