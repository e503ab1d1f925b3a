#include "caustic/postproc/job_io.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/json_file.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"

namespace caustic::postproc {

std::filesystem::path jobPath(const std::filesystem::path& output) {
    std::filesystem::path p = output;
    p.replace_extension(".job.json");
    return p;
}

std::filesystem::path jobProgramPath(const std::filesystem::path& output, std::size_t k) {
    std::filesystem::path p = output;
    std::string ext = ".";
    ext += std::to_string(k + 1);
    ext += output.extension().string();
    p.replace_extension(ext);
    return p;
}

bool isJobPath(const std::filesystem::path& path) {
    const std::string name = path.filename().string();
    constexpr std::string_view kEnd = ".job.json";
    return name.size() > kEnd.size() && name.compare(name.size() - kEnd.size(), kEnd.size(), kEnd) == 0;
}

std::optional<std::filesystem::path> jobOfProgram(const std::filesystem::path& program) {
    // job.K.rml: the stem's own extension is the program's number.
    const std::filesystem::path stem = program.stem();
    const std::string number = stem.extension().string();
    if (number.size() < 2 || number.find_first_not_of("0123456789", 1) != std::string::npos) return std::nullopt;
    std::filesystem::path job = program.parent_path() / stem.stem();
    job += ".job.json";
    if (!std::filesystem::exists(job)) return std::nullopt;
    const Job j = readJobFile(job);
    for (const JobProgram& p : j.programs)
        if (p.file == program.filename().string()) return job;
    return std::nullopt;
}

std::optional<JobFiles> jobOf(const std::filesystem::path& given) {
    JobFiles f;
    if (isJobPath(given)) {
        f.path = given;
    } else if (const std::optional<std::filesystem::path> job = jobOfProgram(given)) {
        f.path = *job;
    } else {
        return std::nullopt;
    }
    f.job = readJobFile(f.path);
    for (const JobProgram& p : f.job.programs) f.programs.push_back(f.path.parent_path() / p.file);
    if (!isJobPath(given) && given.filename() != f.programs.front().filename())
        throw InputError(given.string() + ": a later program of the job " + f.path.string() +
                         " (alone it would skip the tool change): give the job");
    return f;
}

std::string changeInstruction(const Job& job, std::size_t k) {
    const JobProgram& was = job.programs[k - 1];
    const JobProgram& next = job.programs[k];
    const planner::Point3& t = job.touch_off_mm;
    std::string s = "tool change before program ";
    s += std::to_string(k + 1);
    s += " of ";
    s += std::to_string(job.programs.size());
    s += " (";
    s += next.file;
    s += ":";
    for (std::size_t i = 0; i < next.passes.size(); ++i) (s += i ? ", " : " ") += next.passes[i];
    s += "): take out '";
    s += was.tool;
    s += "', put in '";
    s += next.tool;
    s += "'; leave the X and Y origin as they are; set the Z origin with the new cutter's tip on the uncut top face at "
         "X ";
    s += fixed(t.x_mm, 3);
    s += " Y ";
    s += fixed(t.y_mm, 3);
    s += " mm (work frame, from the stock's lower-left corner), the point where '";
    s += job.programs.front().tool;
    s += "' was set";
    return s;
}

std::string jobFileText(const Job& job) {
    nlohmann::json j;
    j["format"] = "caustic-job 1";
    j["language"] = planner::toString(job.language);
    j["machine"] = job.machine;
    j["touch_off_mm"] = {job.touch_off_mm.x_mm, job.touch_off_mm.y_mm, job.touch_off_mm.z_mm};
    j["estimated_s"] = job.estimated_s;
    j["programs"] = nlohmann::json::array();
    for (std::size_t k = 0; k < job.programs.size(); ++k) {
        const JobProgram& p = job.programs[k];
        nlohmann::json e = {{"file", p.file},
                            {"tool", p.tool},
                            {"passes", p.passes},
                            {"bytes", p.bytes},
                            {"estimated_s", p.estimated_s}};
        if (k > 0) e["before"] = changeInstruction(job, k);
        j["programs"].push_back(e);
    }
    return j.dump(2) + "\n";
}

void writeJobFile(const std::filesystem::path& path, const Job& job) { writeFileAtomically(path, jobFileText(job)); }

namespace {

// A time from the sidecar: JSON reads 1e999 as infinity, which no job takes.
double seconds(const nlohmann::json& v, const std::string& what) {
    const double s = v.get<double>();
    if (!std::isfinite(s) || s < 0.0) throw InputError(what + ": estimated_s must be a finite time >= 0");
    return s;
}

Job jobFromJson(const nlohmann::json& j, const std::string& what) {
    Job job;
    try {
        if (!j.is_object() || !j.contains("format") || j.at("format") != "caustic-job 1")
            throw InputError(what + ": not a caustic job sidecar (format \"caustic-job 1\")");
        job.language = planner::parseLanguage(j.at("language").get<std::string>(), what + " language");
        job.machine = j.at("machine").get<std::string>();
        const auto t = j.at("touch_off_mm").get<std::vector<double>>();
        if (t.size() != 3 || !std::isfinite(t[0]) || !std::isfinite(t[1]) || !std::isfinite(t[2]))
            throw InputError(what + ": touch_off_mm needs 3 finite numbers");
        job.touch_off_mm = {t[0], t[1], t[2]};
        job.estimated_s = seconds(j.at("estimated_s"), what);
        for (const auto& p : j.at("programs")) {
            JobProgram q;
            q.file = p.at("file").get<std::string>();
            if (q.file.empty() || std::filesystem::path(q.file).has_parent_path() || q.file == "." || q.file == "..")
                throw InputError(what + ": program '" + q.file + "' is not a file name");
            q.tool = p.at("tool").get<std::string>();
            q.passes = p.at("passes").get<std::vector<std::string>>();
            q.bytes = p.at("bytes").get<std::uint64_t>();
            q.estimated_s = seconds(p.at("estimated_s"), what);
            job.programs.push_back(std::move(q));
        }
    } catch (const nlohmann::json::exception& e) {
        throw InputError(what + ": " + e.what());
    }
    if (job.programs.size() < 2) throw InputError(what + ": a job lists at least two programs");
    return job;
}

}  // namespace

Job parseJobFile(std::string_view text, const std::string& name) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        throw InputError(name + ": " + e.what());
    }
    return jobFromJson(j, name);
}

Job readJobFile(const std::filesystem::path& path) {
    return jobFromJson(readJsonObjectFile(path, "a job sidecar"), path.string());
}

}  // namespace caustic::postproc
