#include "cli/commands.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <new>

#include "caustic/core/io/signal_cleanup.h"
#include "caustic/core/util/error.h"
#include "caustic/machine/streamer.h"
#include "cli/coupon_command.h"
#include "cli/decompose_command.h"
#include "cli/design_command.h"
#include "cli/estimate_command.h"
#include "cli/mesh_command.h"
#include "cli/patch_command.h"
#include "cli/plan_command.h"
#include "cli/ports_command.h"
#include "cli/post_command.h"
#include "cli/run_command.h"
#include "cli/send_command.h"
#include "cli/simulate_command.h"

namespace caustic::cli {
namespace {

void setUpLogging(bool verbose, bool quiet) {
    auto logger = spdlog::stderr_color_mt("caustic");
    logger->set_pattern("%^%l%$: %v");
    logger->set_level(quiet ? spdlog::level::err : verbose ? spdlog::level::debug : spdlog::level::info);
    if (const char* trace = std::getenv("CAUSTIC_TRACE"); trace && *trace) logger->set_level(spdlog::level::trace);
    spdlog::set_default_logger(logger);
}

// The first word that is not one of the main flags must name a subcommand;
// CLI11 alone would say "A subcommand is required" for a misspelt one.
// Returns the misspelt word, or "".
std::string unknownSubcommand(CLI::App& app, int argc, char** argv) {
    for (int k = 1; k < argc; ++k) {
        const std::string a = argv[k];
        if (!a.empty() && a[0] == '-') continue;
        for (const CLI::App* sub : app.get_subcommands({}))
            if (sub->check_name(a)) return "";
        return a;
    }
    return "";
}

// Messages end up on one line, whatever the text inside them.
std::string oneLine(std::string s) {
    for (char& ch : s)
        if (ch == '\n' || ch == '\r') ch = ' ';
    return s;
}

}  // namespace

int run(int argc, char** argv) {
    CLI::App app{"caustic: from a picture to a milled caustic lens"};
    app.require_subcommand(1);
    app.fallthrough();  // --verbose and --quiet also after the subcommand
    bool verbose = false, quiet = false;
    app.add_flag("-v,--verbose", verbose, "Log every step");
    app.add_flag("-q,--quiet", quiet, "Log errors only; no progress bar");

    DecomposeCommand decompose;
    bool decompose_selected = false;
    addDecomposeCommand(app, decompose, decompose_selected);
    DesignCommand design;
    bool design_selected = false;
    addDesignCommand(app, design, design_selected);
    PatchCommand patch;
    bool patch_selected = false;
    addPatchCommand(app, patch, patch_selected);
    SimulateCommand simulate;
    bool simulate_selected = false;
    addSimulateCommand(app, simulate, simulate_selected);
    EstimateCommand estimate;
    bool estimate_selected = false;
    addEstimateCommand(app, estimate, estimate_selected);
    PortsCommand ports;
    bool ports_selected = false;
    addPortsCommand(app, ports, ports_selected);
    PlanCommand plan;
    bool plan_selected = false;
    addPlanCommand(app, plan, plan_selected);
    PostCommand post;
    bool post_selected = false;
    addPostCommand(app, post, post_selected);
    SendCommand send;
    bool send_selected = false;
    addSendCommand(app, send, send_selected);
    DryRunCommand dry_run;
    bool dry_run_selected = false;
    addDryRunCommand(app, dry_run, dry_run_selected);
    DeviceSimCommand device_sim;
    bool device_sim_selected = false;
    addDeviceSimCommand(app, device_sim, device_sim_selected);
    MeshCommand mesh;
    bool mesh_selected = false;
    addMeshCommand(app, mesh, mesh_selected);
    RunCommand run_all;
    bool run_selected = false;
    addRunCommand(app, run_all, run_selected);
    CouponCommand coupon;
    bool coupon_selected = false;
    addCouponCommand(app, coupon, coupon_selected);

    if (const std::string word = unknownSubcommand(app, argc, argv); !word.empty()) {
        std::fprintf(stderr, "caustic: error: unknown command '%s' (see --help)\n", oneLine(word).c_str());
        return 2;
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "caustic: error: %s (see --help)\n", oneLine(e.what()).c_str());
        return 2;
    }
    setUpLogging(verbose, quiet);
    installSignalCleanup();  // an interrupted command leaves none of its temporaries
    try {
        if (decompose_selected) runDecompose(decompose, !quiet);
        if (design_selected) runDesign(design, !quiet);
        if (patch_selected) runPatch(patch);
        if (simulate_selected) runSimulate(simulate, !quiet);
        if (post_selected) runPost(post);
        if (estimate_selected) runEstimate(estimate);
        if (ports_selected) runPorts(ports);
        if (plan_selected) runPlan(plan, !quiet);
        if (send_selected) {
            std::string line = "caustic";
            for (int k = 1; k < argc; ++k) line += std::string(" ") + argv[k];
            runSend(send, !quiet, line);
        }
        if (dry_run_selected) runDryRun(dry_run, !quiet);
        if (device_sim_selected) runDeviceSim(device_sim);
        if (mesh_selected) runMesh(mesh);
        if (run_selected) runRun(run_all, !quiet);
        if (coupon_selected) runCoupon(coupon);
        return 0;
    } catch (const InputError& e) {
        std::fprintf(stderr, "caustic: error: %s\n", oneLine(e.what()).c_str());
        return 2;
    } catch (const machine::JobError& e) {
        std::fprintf(stderr, "caustic: error: %s\n", oneLine(e.what()).c_str());
        return 3;
    } catch (const std::filesystem::filesystem_error& e) {
        // The surroundings refused: a directory that cannot be made, a path in /proc, no room.
        std::fprintf(stderr, "caustic: error: %s: %s\n", e.path1().string().c_str(), e.code().message().c_str());
        return 2;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "caustic: error: out of memory\n");
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "caustic: internal error: %s\n", oneLine(e.what()).c_str());
        return 1;
    }
}

}  // namespace caustic::cli
