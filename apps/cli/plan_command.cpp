#include "cli/plan_command.h"

#include <CLI/CLI.hpp>

#include <spdlog/spdlog.h>

#include "caustic/core/io/user_files.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/machine_config.h"
#include "caustic/pipeline/plan_files.h"
#include "caustic/planner/plan.h"
#include "cli/parse.h"
#include "cli/progress_bar.h"

namespace caustic::cli {

void addPlanCommand(CLI::App& app, PlanCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("plan", "Tool-compensated draft and fine toolpaths of a surface");
    sub->add_option("SURFACE", c.surface, "Surface PFM (with its JSON sidecar)")->required();
    sub->add_option("-o,--output", c.output, "Plan directory to write (draft.ctp, fine.ctp, plan.json, previews)")
        ->required();
    sub->add_option("--machine", c.machine, "Machine file (default: the EGX-600, configs/machines/egx-600.toml)");
    sub->add_option("--tool", c.tool, "Tool file (default: the C2-171-010K, configs/tools/c2-171-010k.toml)");
    sub->add_option("--stock", c.stock,
                    "Stock file (default: 100 x 100 x 10 mm PMMA, configs/stock/pmma-100x100x10.toml)");
    sub->add_option("--rough-tool", c.rough_tool,
                    "End mill that roughs first (e.g. configs/tools/flat-3.175mm.toml); the tool then cuts the rest "
                    "and the fine pass");
    sub->add_option("--axis", c.axis, "Raster lines along x or y")->capture_default_str();
    sub->add_flag("--one-way", c.one_way,
                  "Cut every line in the same direction, retracting between them (default zig-zag)");
    sub->add_option("--tolerance-mm", c.tolerance_mm,
                    "One-sided simplification tolerance, below the machine's resolution (mm)")
        ->capture_default_str();
    sub->add_option("--margin-mm", c.margin_mm, "Moat cleared around the part, clipped to the stock (mm)")
        ->capture_default_str();
    sub->add_option("--draft-stepover-mm", c.draft_stepover_mm, "Draft line spacing (mm; default from the tool file)");
    sub->add_option("--fine-stepover-mm", c.fine_stepover_mm, "Fine line spacing (mm; default from the tool file)");
    sub->add_option("--offset-mm", c.offset_mm, "The part's lower-left corner X,Y in the stock (mm; default centred)");
    sub->add_flag("--no-simulate", c.no_simulate,
                  "Skip the material-removal simulation (no gouge or residual figures)");
    sub->add_flag("--no-draft", c.no_draft, "Plan the fine pass only");
    sub->add_flag("--no-lattice", c.no_lattice,
                  "The fine pass simplified one-sidedly and rounded up by the post, not on the machine's lattice");
    sub->add_option("--band-um", c.band_um,
                    "The lattice fine pass's band ABOVE,BELOW the compensated tip path (um; default 2,1)");
    sub->callback([&selected] { selected = true; });
}

void runPlan(const PlanCommand& c, bool show_progress) {
    // Everything is read and checked before anything is written.
    if (c.axis != "x" && c.axis != "y") throw InputError("--axis must be x or y, got " + c.axis);
    const planner::Machine machine = c.machine ? pipeline::readMachine(*c.machine) : planner::Machine{};
    planner::Tool tool = c.tool ? pipeline::readTool(*c.tool) : planner::Tool{};
    if (c.draft_stepover_mm) tool.draft.stepover_mm = *c.draft_stepover_mm;
    if (c.fine_stepover_mm) tool.fine.stepover_mm = *c.fine_stepover_mm;
    planner::validate(tool, c.tool ? c.tool->string() : "the built-in tool");
    const planner::Stock stock = c.stock ? pipeline::readStock(*c.stock, machine) : planner::Stock{};
    const Surface surface = readSurface(c.surface);
    planner::PlanOptions o;
    o.axis = c.axis[0];
    o.zigzag = !c.one_way;
    o.tolerance_mm = c.tolerance_mm;
    o.margin_mm = c.margin_mm;
    o.simulate = !c.no_simulate;
    o.draft = !c.no_draft;
    if (c.rough_tool) o.rough_tool = pipeline::readTool(*c.rough_tool);
    o.lattice_fine = !c.no_lattice;
    if (c.band_um) {
        const std::vector<double> v = parseNumbers(*c.band_um, 2, "--band-um");
        for (double um : v)
            if (!(um >= 0.0) || !(um <= 100.0))
                throw InputError("--band-um: each of ABOVE,BELOW must be 0..100 um, got " + *c.band_um);
        o.band = {v[0] * 1e-3, v[1] * 1e-3};
    }
    if (c.offset_mm) {
        const std::vector<double> v = parseNumbers(*c.offset_mm, 2, "--offset-mm");
        o.offset_mm = Eigen::Vector2d(v[0], v[1]);
    }
    if (std::filesystem::exists(c.output) && !std::filesystem::is_directory(c.output))
        throw InputError(c.output.string() + ": exists and is not a directory");
    std::vector<std::filesystem::path> inputs{c.surface, sidecarPath(c.surface), previewPath(c.surface)};
    for (const auto& p : {c.machine, c.tool, c.stock})
        if (p) inputs.push_back(*p);
    std::vector<std::filesystem::path> outputs{c.output / "plan.json"};
    for (const char* pass : {"draft", "fine"})
        for (const char* ext : {".ctp", ".png"}) outputs.push_back(c.output / (std::string(pass) + ext));
    checkOutputs(outputs, inputs);

    ProgressBar bar(show_progress);
    const planner::Plan plan =
        planner::planSurface(surface, machine, tool, stock, o, c.surface.string(), bar.callback());
    bar.finish();
    pipeline::writePlanDirectory(c.output, plan, machine, tool, stock, o, c.surface.string(), surface.pixel_mm,
                                 c.surface);
}

}  // namespace caustic::cli
