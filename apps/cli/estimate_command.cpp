#include "cli/estimate_command.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"
#include "caustic/postproc/program_estimate.h"
#include "caustic/postproc/program_io.h"
#include "caustic/postproc/program_reader.h"
#include "caustic/pipeline/config/machine_config.h"
#include "caustic/pipeline/mill.h"

namespace caustic::cli {
postproc::Language programLanguage(const std::filesystem::path& file, const std::optional<std::string>& format) {
    if (format) return planner::parseLanguage(*format, "--format");
    return postproc::languageOfFile(file);
}

void addEstimateCommand(CLI::App& app, EstimateCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("estimate", "Time, distance and link rate of a program, per pass");
    sub->add_option("PROGRAM", c.program, "Program (.rml RML-1, .nc G-code), with its sidecar PROGRAM.json if any")
        ->required();
    sub->add_option("--machine", c.machine, "Machine file (default: the EGX-600, configs/machines/egx-600.toml)");
    sub->add_option("--format", c.format, "Program language: rml or gcode (default: from the extension)");
    sub->add_option("--json", c.json, "Write the figures as JSON");
    sub->callback([&selected] { selected = true; });
}

void runEstimate(const EstimateCommand& c) {
    const planner::Machine machine = c.machine ? pipeline::readMachine(*c.machine) : planner::Machine{};
    const postproc::Language lang = programLanguage(c.program, c.format);
    postproc::ReadOptions ro;
    ro.machine = machine;
    postproc::ParsedProgram parsed = postproc::readProgramFile(c.program, lang, ro);
    const bool sidecar = postproc::readProgramMetadata(c.program, parsed.program);
    if (!sidecar) spdlog::info("{}: no sidecar ({}): the whole program is one pass", c.program.string(),
                               postproc::metadataPath(c.program).filename().string());
    const postproc::ProgramEstimate e = postproc::estimateProgram(parsed, machine);

    const double cap = e.link_capacity_bytes_s;
    std::printf("%s: %s, %zu bytes, %zu commands%s\n", c.program.string().c_str(),
                lang == postproc::Language::Rml1 ? "RML-1" : "G-code", parsed.program.text.size(),
                parsed.program.commands.size(),
                parsed.program.machine.empty() ? ""
                                               : (" (" + parsed.program.machine + ", " + parsed.program.tool + ")").c_str());
    std::printf("%-18s %10s %12s %12s %12s %12s %12s %14s\n", "pass", "time", "distance_m", "cut_m", "bytes",
                "link_B/s", "peak_B/s", "with_link");
    for (const auto& p : e.passes)
        std::printf("%-18s %10s %12.3f %12.3f %12.0f %12.1f %12.1f %14s\n", p.name.c_str(), hms(p.time_s).c_str(),
                    p.distance_mm / 1000.0, p.cut_mm / 1000.0, p.bytes, p.link_bytes_s, p.peak_link_bytes_s,
                    hms(p.link_limited_time_s).c_str());
    std::printf("%-18s %10s %12.3f %12.3f %12.0f %12s %12s %14s\n", "total", hms(e.time_s).c_str(),
                e.distance_mm / 1000.0, e.cut_mm / 1000.0, e.bytes, "", "", hms(e.link_limited_time_s).c_str());
    std::printf("link: %d baud, %d bits a byte: %.0f B/s\n", machine.baud_rate, machine.frame_bits, cap);
    for (const auto& p : e.passes)
        if (!p.link_keeps_up)
            spdlog::warn("pass '{}': needs {:.0f} B/s on average and {:.0f} B/s at its peak at its feed, but the link "
                         "carries {:.0f} B/s: the mill waits for the cable ({} instead of {})",
                         p.name, p.link_bytes_s, p.peak_link_bytes_s, cap, hms(p.link_limited_time_s), hms(p.time_s));

    if (c.json) writeFileAtomically(*c.json, pipeline::estimateJson(c.program, lang, parsed, e).dump(2) + "\n");
}

}  // namespace caustic::cli
