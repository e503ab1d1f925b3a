#include "caustic/postproc/program_io.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/json_file.h"
#include "caustic/core/util/error.h"

namespace caustic::postproc {

std::filesystem::path metadataPath(const std::filesystem::path& program) {
    std::filesystem::path p = program;
    p += ".json";
    return p;
}

namespace {

// In microns, as plan.json's fine pass records its band; line lengths in mm.
nlohmann::json bandJson(const PassBand& b) {
    const planner::BandMeasure& m = b.measured;
    return {{"band_above_um", b.band.above_mm * 1e3},
            {"band_below_um", b.band.below_mm * 1e3},
            {"max_above_um", m.max_above_mm * 1e3},
            {"max_below_um", m.max_below_mm * 1e3},
            {"line_mm", m.line_mm},
            {"outside_band_mm", m.outside_mm},
            {"moves", m.moves}};
}

PassBand bandFromJson(const nlohmann::json& j) {
    PassBand b;
    b.band.above_mm = j.at("band_above_um").get<double>() * 1e-3;
    b.band.below_mm = j.at("band_below_um").get<double>() * 1e-3;
    b.measured.max_above_mm = j.at("max_above_um").get<double>() * 1e-3;
    b.measured.max_below_mm = j.at("max_below_um").get<double>() * 1e-3;
    b.measured.line_mm = j.at("line_mm").get<double>();
    b.measured.outside_mm = j.at("outside_band_mm").get<double>();
    b.measured.moves = j.at("moves").get<std::size_t>();
    return b;
}

}  // namespace

void writeProgramFiles(const std::filesystem::path& path, const Program& program) {
    nlohmann::json j;
    j["format"] = "caustic-program 1";
    j["language"] = planner::toString(program.language);
    j["machine"] = program.machine;
    j["tool"] = program.tool;
    j["bytes"] = program.text.size();
    j["commands"] = program.commands.size();
    j["estimated_s"] = program.estimated_s;
    j["passes"] = nlohmann::json::array();
    for (const ProgramPass& p : program.passes) {
        std::uint64_t bytes = 0;
        for (std::size_t c = p.first_command; c < p.end_command && c < program.commands.size(); ++c)
            bytes += program.commands[c].length;
        nlohmann::json q = {{"name", p.name},
                            {"first_command", p.first_command},
                            {"end_command", p.end_command},
                            {"commands", p.end_command - p.first_command},
                            {"bytes", bytes},
                            {"feed_mm_s", p.feed_mm_s},
                            {"plunge_feed_mm_s", p.plunge_feed_mm_s},
                            {"rapid_mm_s", p.rapid_mm_s},
                            {"spindle_rpm", p.spindle_rpm},
                            {"safe_z_mm", p.safe_z_mm},
                            {"estimated_s", p.estimated_s}};
        if (p.band) q["band"] = bandJson(*p.band);
        j["passes"].push_back(q);
    }
    const QuantisationReport& q = program.quantisation;
    j["quantisation"] = {{"max_xy_error_mm", q.max_xy_error_mm},
                         {"max_z_raise_mm", q.max_z_raise_mm},
                         {"mean_z_raise_mm", q.mean_z_raise_mm},
                         {"points", q.points},
                         {"merged_points", q.merged_points}};
    writeFileAtomically(path, program.text);
    writeFileAtomically(metadataPath(path), j.dump(2) + "\n");
}

bool readProgramMetadata(const std::filesystem::path& path, Program& program) {
    const std::filesystem::path meta = metadataPath(path);
    std::error_code ec;
    if (!std::filesystem::exists(std::filesystem::symlink_status(meta, ec))) return false;
    const std::string what = meta.string();
    const nlohmann::json j = readJsonObjectFile(meta, "a program sidecar");
    try {
        if (j.at("format").get<std::string>() != "caustic-program 1")
            throw InputError(what + ": not a caustic program sidecar (format " + j.at("format").dump() + ")");
        const std::string lang = j.at("language").get<std::string>();
        if ((lang == "rml") != (program.language == Language::Rml1))
            throw InputError(what + ": describes a " + lang + " program, not this one");
        if (j.at("bytes").get<std::uint64_t>() != program.text.size() ||
            j.at("commands").get<std::uint64_t>() != program.commands.size())
            throw InputError(what + ": describes " + j.at("bytes").dump() + " bytes in " + j.at("commands").dump() +
                             " commands, but " + path.string() + " has " + std::to_string(program.text.size()) +
                             " in " + std::to_string(program.commands.size()) + " (edited since it was posted?)");
        program.machine = j.at("machine").get<std::string>();
        program.tool = j.at("tool").get<std::string>();
        program.estimated_s = j.at("estimated_s").get<double>();
        program.passes.clear();
        for (const auto& p : j.at("passes")) {
            ProgramPass q;
            q.name = p.at("name").get<std::string>();
            q.first_command = p.at("first_command").get<std::size_t>();
            q.end_command = p.at("end_command").get<std::size_t>();
            if (q.first_command > q.end_command || q.end_command > program.commands.size() ||
                (!program.passes.empty() && q.first_command < program.passes.back().end_command))
                throw InputError(what + ": pass '" + q.name + "' has commands [" + std::to_string(q.first_command) +
                                 ", " + std::to_string(q.end_command) + ") out of order or out of the program");
            q.feed_mm_s = p.at("feed_mm_s").get<double>();
            q.plunge_feed_mm_s = p.at("plunge_feed_mm_s").get<double>();
            q.rapid_mm_s = p.at("rapid_mm_s").get<double>();
            q.spindle_rpm = p.at("spindle_rpm").get<double>();
            q.safe_z_mm = p.at("safe_z_mm").get<double>();
            q.estimated_s = p.at("estimated_s").get<double>();
            if (p.contains("band")) q.band = bandFromJson(p.at("band"));
            program.passes.push_back(q);
        }
        for (std::size_t k = 0; k < program.passes.size(); ++k)
            for (std::size_t i = program.passes[k].first_command; i < program.passes[k].end_command; ++i)
                program.commands[i].pass = static_cast<std::int32_t>(k);
        const auto& q = j.at("quantisation");
        program.quantisation.max_xy_error_mm = q.at("max_xy_error_mm").get<double>();
        program.quantisation.max_z_raise_mm = q.at("max_z_raise_mm").get<double>();
        program.quantisation.mean_z_raise_mm = q.at("mean_z_raise_mm").get<double>();
        program.quantisation.points = q.at("points").get<std::size_t>();
        program.quantisation.merged_points = q.at("merged_points").get<std::size_t>();
    } catch (const nlohmann::json::exception& e) {
        throw InputError(what + ": " + e.what());
    }
    return true;
}

}  // namespace caustic::postproc
