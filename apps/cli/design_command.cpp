#include "cli/design_command.h"

#include "caustic/core/util/error.h"
#include "caustic/pipeline/design.h"
#include "cli/progress_bar.h"

namespace caustic::cli {

void addDesignCommand(CLI::App& app, DesignCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("design", "Design the whole lens for a picture: mixture, surface, mesh, caustic");
    sub->add_option("IMAGE", c.image, "Target picture (PNG or JPEG)")->required();
    sub->add_option("-o,--output", c.output_dir, "Directory to write into (created if missing)")->required();
    sub->add_option("--job", c.job, "Job file (TOML); default: the paper's setup (configs/jobs/paper.toml)");
    sub->add_option("--mixture", c.mixture, "Design from this mixture.json (made for the same image and width) instead of decomposing");
    sub->add_option("--mode", c.mode, "How patches become one surface: patches (default) or global");
    sub->callback([&selected] { selected = true; });
}

pipeline::DesignJob designJob(const DesignCommand& c) {
    return pipeline::loadDesignJob(c.job, c.mode);
}

void runDesign(const DesignCommand& c, bool show_progress) {
    const pipeline::DesignJob job = designJob(c);
    if (std::filesystem::exists(c.output_dir) && !std::filesystem::is_directory(c.output_dir))
        throw InputError(c.output_dir.string() + ": exists and is not a directory");
    ProgressBar bar(show_progress);
    const pipeline::DesignOutcome d = pipeline::design(job, {c.image, c.mixture}, bar.sink());
    pipeline::writeDesignFiles(c.output_dir, d);
}

}  // namespace caustic::cli
