#include "cli/run_command.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/util/error.h"
#include "caustic/pipeline/run.h"
#include "cli/progress_bar.h"

namespace caustic::cli {
namespace {

namespace fs = std::filesystem;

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

// Whether `out` holds an earlier run to replace (false: absent or empty); throws
// InputError for anything else there.
bool replacesEarlierRun(const fs::path& out, const fs::path& given) {
    if (!fs::exists(out)) return false;
    if (!fs::is_directory(out)) throw InputError(given.string() + ": exists and is not a directory");
    if (fs::is_empty(out)) return false;
    if (!fs::exists(out / "run.json"))
        throw InputError(given.string() +
                         ": exists, is not empty and is not an earlier run (no run.json); choose another directory");
    return true;
}

// The staging directory into place, over an earlier run if `replace`.
void moveIntoPlace(const fs::path& stage, const fs::path& out, bool replace) {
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
}

}  // namespace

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
    // Everything is read and checked before any work or any file.
    const pipeline::RunJob job = pipeline::loadRunJob(c.image, c.job);
    const fs::path out_abs = fs::absolute(c.output_dir).lexically_normal();
    const fs::path out = out_abs.filename().empty() ? out_abs.parent_path() : out_abs;
    const bool replace = replacesEarlierRun(out, c.output_dir);
    const std::string tag = "." + out.filename().string() + ".partial-" + std::to_string(::getpid());
    StagingGuard guard{out.parent_path() / tag};
    const fs::path stage = guard.dir;
    fs::create_directories(out.parent_path());
    fs::remove_all(stage);
    fs::create_directories(stage);

    pipeline::StepClock clock(9);
    ProgressBar bar(show_progress);
    const pipeline::RunOutcome r = pipeline::runJob(job, stage, clock, bar.sink());

    clock.begin("finish");
    writeFileAtomically(stage / "index.html", r.html);
    writeFileAtomically(stage / "run.json", pipeline::runJson(r).dump(2) + "\n");
    moveIntoPlace(stage, out, replace);
    guard.keep = true;
    clock.end();
    spdlog::info("wrote {} ({:.1f} s{}); open {}", c.output_dir.string(), r.seconds,
                 r.warnings.empty() ? std::string() : fmt::format(", {} warning(s)", r.warnings.size()),
                 (c.output_dir / "index.html").string());
}

}  // namespace caustic::cli
