#include "cli/send_command.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/util/error.h"
#include "caustic/core/io/pfm.h"
#include "caustic/core/lens/surface.h"
#include "caustic/machine/device_link.h"
#include "caustic/machine/grbl_device.h"
#include "caustic/machine/journal.h"
#include "caustic/machine/port_lock.h"
#include "caustic/machine/roland_device.h"
#include "caustic/machine/streamer.h"
#include "caustic/machine/termios_transport.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/machine.h"
#include "caustic/postproc/post_options.h"
#include "caustic/postproc/program_io.h"
#include "caustic/postproc/program_reader.h"
#include "caustic/core/util/format.h"
#include "caustic/pipeline/config/machine_config.h"
#include "caustic/pipeline/dry_run.h"
#include "cli/progress_bar.h"

namespace caustic::cli {
namespace {

std::atomic<int> g_control{0};

extern "C" void onSignal(int sig) {
    if (sig == SIGUSR1) g_control.store(static_cast<int>(machine::StreamControl::pause));
    else if (sig == SIGUSR2) g_control.store(static_cast<int>(machine::StreamControl::run));
    else if (g_control.exchange(static_cast<int>(machine::StreamControl::abort)) == static_cast<int>(machine::StreamControl::abort)) {
        // A second Ctrl-C while the safe stop runs: the operator wants out now.
        std::signal(sig, SIG_DFL);
        std::raise(sig);
    }
}

planner::Machine loadMachine(const std::optional<std::filesystem::path>& path) {
    return path ? pipeline::readMachine(*path) : planner::Machine{};
}

// The language: the sidecar's (PROGRAM.json, as `caustic post` writes it), else the extension's.
postproc::Language programLanguage(const std::filesystem::path& path) {
    const std::filesystem::path sidecar = postproc::metadataPath(path);
    std::ifstream in(sidecar, std::ios::binary);
    if (in) {
        try {
            const nlohmann::json j = nlohmann::json::parse(in);
            if (j.contains("language")) {
                const std::string l = j.at("language").get<std::string>();
                if (l == "rml") return postproc::Language::Rml1;
                if (l == "gcode") return postproc::Language::Gcode;
                throw InputError(sidecar.string() + ": language must be rml or gcode, got '" + l + "'");
            }
        } catch (const nlohmann::json::exception& e) {
            throw InputError(sidecar.string() + ": " + e.what());
        }
    }
    return postproc::languageOfFile(path);
}

postproc::ParsedProgram loadProgram(const std::filesystem::path& path, const postproc::ReadOptions& read) {
    return postproc::readProgramFile(path, programLanguage(path), read);
}

// The grbl simulator's soft limits: the machine's envelope around the stock, and the stock's floor.
machine::GrblDeviceOptions grblLimits(machine::GrblDeviceOptions o, const planner::Machine& m, const planner::Stock& stock) {
    o.limits_mm = postproc::envelopeInWorkFrame(m, stock);
    o.floor_z_mm = -stock.thickness_mm;
    return o;
}

// What dry-run needs of a plan to give the as-milled face in the optics frame.
struct PlanFrame {
    planner::PartPlacement placement;
    planner::Stock stock;
    Surface design;
    std::filesystem::path design_path;
};

PlanFrame readPlanFrame(const std::filesystem::path& dir, const std::optional<std::filesystem::path>& design,
                        const planner::Machine& m) {
    const std::filesystem::path json_path = dir / "plan.json";
    std::ifstream in(json_path, std::ios::binary);
    if (!in) throw InputError(dir.string() + ": no plan.json (not a plan directory, or an incomplete plan)");
    PlanFrame f;
    std::string surface;
    try {
        const nlohmann::json j = nlohmann::json::parse(in);
        const auto& pl = j.at("placement");
        f.placement.machine_x0_mm = pl.at("machine_x0_mm").get<double>();
        f.placement.machine_y0_mm = pl.at("machine_y0_mm").get<double>();
        f.placement.floor_z_mm = pl.at("floor_z_mm").get<double>();
        f.placement.width_mm = pl.at("width_mm").get<double>();
        f.placement.height_mm = pl.at("height_mm").get<double>();
        const auto& s = j.at("stock");
        f.stock.name = s.at("name").get<std::string>();
        const auto size = s.at("size_mm").get<std::vector<double>>();
        const auto table = s.at("table_mm").get<std::vector<double>>();
        if (size.size() != 3 || table.size() != 3) throw InputError(json_path.string() + ": stock size_mm and table_mm need 3 numbers");
        f.stock.size_x_mm = size[0];
        f.stock.size_y_mm = size[1];
        f.stock.thickness_mm = size[2];
        f.stock.table_x_mm = table[0];
        f.stock.table_y_mm = table[1];
        f.stock.table_z_mm = table[2];
        surface = j.at("surface").get<std::string>();
    } catch (const nlohmann::json::exception& e) {
        throw InputError(json_path.string() + ": " + e.what());
    }
    planner::validate(f.stock, m, json_path.string() + " stock");
    // The design: --design, else plan.json's surface (as given to `caustic plan`, or beside the plan).
    if (design) {
        f.design_path = *design;
    } else {
        f.design_path = surface;
        if (!std::filesystem::exists(f.design_path) && std::filesystem::exists(dir / std::filesystem::path(surface).filename()))
            f.design_path = dir / std::filesystem::path(surface).filename();
        if (!std::filesystem::exists(f.design_path))
            throw InputError(json_path.string() + ": its surface " + surface + " is not there; give --design SURFACE.pfm");
    }
    f.design = readSurface(f.design_path);
    f.placement.optics_origin_mm = f.design.origin_mm;
    return f;
}

}  // namespace

void addSendCommand(CLI::App& app, SendCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("send", "Stream a program to the mill (or to the simulator), with a journal to resume from");
    sub->add_option("PROGRAM", c.program, "Program (.rml RML-1, .nc G-code; the sidecar PROGRAM.json names the language if any)")->required();
    CLI::Option* port = sub->add_option("--port", c.port, "Serial port (/dev/ttyUSB0) or pseudo-terminal (/dev/pts/N)");
    CLI::Option* sim = sub->add_flag("--simulate", c.simulate, "Send to the in-process simulator (Roland for RML-1, grbl for G-code)");
    port->excludes(sim);
    sub->add_option("--journal", c.journal, "Journal file: what the device confirmed (append-only)");
    sub->add_flag("--resume", c.resume, "Resume from the journal's first unconfirmed command");
    sub->add_option("--baud", c.baud, "Baud rate (default 9600 for RML-1, 115200 for G-code)");
    sub->add_option("--flow", c.flow, "Flow control: rtscts, dtrdsr, xonxoff or none (default rtscts for RML-1, none for G-code)");
    sub->add_option("--grbl-mode", c.grbl_mode, "G-code streaming: char-count (default) or send-response");
    sub->add_option("--machine", c.machine, "Machine file (default: the built-in Roland EGX-600)");
    sub->add_option("--stock", c.stock, "With --simulate: stock file for the travel limits, as dry-run (default: the built-in stock)");
    sub->add_option("--poll-s", c.poll_interval_s, "Status query interval (s, default 0.25)");
    sub->add_option("--reply-timeout-s", c.reply_timeout_s, "An unanswered query means a stalled device (s, default 5)");
    sub->add_option("--stall-timeout-s", c.stall_timeout_s, "No progress for this long past the time model: stalled (s, default 10)");
    sub->callback([&selected] { selected = true; });
}

void addDryRunCommand(CLI::App& app, DryRunCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("dry-run", "Run a program on the simulated mill: the as-milled stock and the simulated time");
    sub->add_option("PROGRAM", c.program, "Program (.rml RML-1, .nc G-code)")->required();
    sub->add_option("-o,--output", c.output, "As-milled stock (PFM, machine-frame z in mm; JSON sidecar beside it); with --plan the as-milled Surface")->required();
    sub->add_option("--machine", c.machine, "Machine file (default: the built-in Roland EGX-600)");
    sub->add_option("--tool", c.tool, "Tool file (default: the built-in C2-171-010K, 30 degree cone: unverified)");
    sub->add_option("--stock", c.stock, "Stock file (default: the built-in 100 x 100 x 10 mm PMMA)");
    sub->add_option("--pixel-mm", c.pixel_mm, "Heightmap pitch (mm, default 0.05; with --plan the design's)");
    sub->add_option("--plan", c.plan, "Plan directory (plan.json): write the as-milled face as an optics-frame Surface for `caustic simulate`");
    sub->add_option("--design", c.design, "With --plan: the designed surface (default: plan.json's surface)");
    sub->callback([&selected] { selected = true; });
}

void addDeviceSimCommand(CLI::App& app, DeviceSimCommand& c, bool& selected) {
    CLI::App* sub = app.add_subcommand("device-sim", "A simulated mill on a pseudo-terminal (for tests)");
    sub->group("");  // hidden
    sub->add_option("--dialect", c.dialect, "rml or gcode");
    sub->add_option("--port-file", c.port_file, "Write the pty's path here")->required();
    sub->add_option("--log", c.log, "Executed commands, one a line");
    sub->add_option("--machine", c.machine, "Machine file");
    sub->add_option("--buffer-bytes", c.buffer_bytes, "Receive buffer (bytes)");
    sub->add_option("--stop-free", c.stop_free_bytes, "XOFF below this much room (bytes)");
    sub->add_option("--resume-free", c.resume_free_bytes, "XON at this much room (bytes)");
    sub->add_option("--time-scale", c.time_scale, "Device seconds per real second");
    sub->add_option("--stall-after", c.stall_after, "Fault: go silent after this many commands");
    sub->add_option("--error-at", c.error_at, "Fault: this command (0-based) fails");
    sub->add_option("--error-code", c.error_code, "Fault: with this code (ESC.E; grbl error:N)");
    sub->add_option("--garbage-after", c.garbage_after, "Fault: answer garbage after this many commands");
    sub->add_option("--hangup-after", c.hangup_after, "Fault: close the pty after this many commands, then open a new one");
    sub->add_flag("--mute", c.mute, "rml: answer no status queries (ESC.O, ESC.E, ESC.B), only the handshake (a flow-control-only mill)");
    sub->add_flag("--power-cut", c.power_cut, "Fault: with --hangup-after, the device also loses power (its buffer and modal state)");
    sub->add_option("--idle-exit-s", c.idle_exit_s, "Exit after this long with nothing to do (s)");
    sub->callback([&selected] { selected = true; });
}

void runSend(const SendCommand& c, bool show_progress, const std::string& command_line) {
    if (!c.port && !c.simulate) throw InputError("send: give --port P or --simulate");
    if (c.resume && !c.journal) throw InputError("send: --resume needs --journal F");
    const bool gcode = programLanguage(c.program) == postproc::Language::Gcode;
    machine::SerialSettings settings;
    settings.baud = c.baud.value_or(gcode ? 115200 : 9600);
    settings.flow = machine::parseFlowControl(c.flow.value_or(gcode ? "none" : "rtscts"));
    machine::checkSettings(settings);
    const machine::GrblMode grbl_mode = machine::parseGrblMode(c.grbl_mode);
    machine::StreamOptions o;
    o.poll_interval_s = c.poll_interval_s;
    o.reply_timeout_s = c.reply_timeout_s;
    o.stall_timeout_s = c.stall_timeout_s;
    o.grbl_mode = grbl_mode;
    o.flow_control = c.simulate || settings.flow != machine::FlowControl::none;
    machine::validate(o);
    if (c.stock && !c.simulate) throw InputError("send: --stock is for --simulate (the simulator's travel limits)");
    const planner::Machine m = loadMachine(c.machine);
    const planner::Stock stock = c.stock ? pipeline::readStock(*c.stock, m) : planner::Stock{};
    postproc::ReadOptions read;
    read.machine = m;
    const postproc::ParsedProgram program = loadProgram(c.program, read);
    const std::size_t n = program.program.commands.size();
    if (!program.errors.empty()) throw InputError("send: the program has errors: " + program.errors.front().describe());
    machine::checkSpindleOnWhileCutting(program);

    std::optional<machine::Journal> journal;
    const std::uint64_t hash = machine::programHash(program.program.text);
    if (c.journal) {
        std::error_code ec;
        const bool exists = std::filesystem::exists(*c.journal, ec) && std::filesystem::file_size(*c.journal, ec) > 0;
        if (c.resume) {
            if (!exists) throw InputError(c.journal->string() + ": no journal to resume from");
            const machine::JournalState s = machine::readJournal(*c.journal);
            if (s.program_hash != hash || s.commands != n)
                throw InputError(c.journal->string() + ": the journal is of another program (or the program changed)");
            if (s.finished) throw InputError(c.journal->string() + ": the job already finished");
            const machine::ResumePoint at = machine::resumePoint(program, s, static_cast<std::size_t>(m.rml_buffer_bytes));
            o.resume_from = at.from;
            if (at.start_over)
                spdlog::warn("{}: the mill did not confirm what ran, and among what may have to run again is a command that "
                             "may not be repeated: the job starts over from its first command ({} commands, {} bytes, run "
                             "again at most)",
                             c.journal->string(), at.repeat_commands, at.repeat_bytes);
            else if (at.unconfirmed)
                spdlog::warn("{}: the mill did not confirm what ran: resuming at command {}, {} commands ({} bytes, at most "
                             "rml_buffer_bytes = {} of the machine file behind the last one sent, and the one running) "
                             "may run again, absolute moves along the same path",
                             c.journal->string(), at.from + 1, at.repeat_commands, at.repeat_bytes, m.rml_buffer_bytes);
            // Check the re-entry before anything is opened.
            if (at.from > 0) machine::reentryCommands(program, at.from, m, read, o);
        } else if (exists) {
            throw InputError(c.journal->string() + ": a journal exists; resume with --resume, or remove it to start over");
        }
        journal.emplace(*c.journal, hash, n, c.program.string());
        o.journal = &*journal;
    }

    std::unique_ptr<machine::Device> device;
    std::unique_ptr<machine::Transport> link;
    std::optional<machine::PortLock> lock;
    if (c.simulate) {
        if (gcode)  // the travel limits dry-run enforces
            device = std::make_unique<machine::GrblDevice>(m, grblLimits({}, m, stock), read);
        else
            device = std::make_unique<machine::RolandDevice>(m, machine::RolandDeviceOptions{}, read);
        device->keepMoves(false);
        link = std::make_unique<machine::SimulatedLink>(*device, planner::linkBytesPerSecond(m));
    } else {
        lock.emplace(*c.port, command_line);
        link = machine::openTransport(*c.port, settings);
    }
    g_control.store(0);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::signal(SIGUSR1, onSignal);
    std::signal(SIGUSR2, onSignal);
    o.control = &g_control;
    ProgressBar bar(show_progress);
    o.progress = [&](const machine::StreamProgress& p) {
        bar.update(p.paused ? "paused" : "send", p.total ? static_cast<double>(p.done) / p.total : 1.0,
                   std::to_string(p.done) + "/" + std::to_string(p.total) + " done, ETA " + hms(p.eta_s));
    };
    spdlog::info("{}: {} commands, {} bytes to {}{}{}", c.program.string(), n, program.program.text.size(), link->name(),
                 gcode ? " (grbl, " + machine::toString(grbl_mode) + ")" : "", o.resume_from ? ", resuming at command " + std::to_string(o.resume_from + 1) : "");
    machine::StreamResult r;
    try {
        r = machine::streamProgram(program, *link, m, read, o);
    } catch (...) {
        bar.finish();
        std::signal(SIGINT, SIG_DFL);
        std::signal(SIGTERM, SIG_DFL);
        throw;
    }
    bar.finish();
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    spdlog::info("done: {} commands in {} ({} bytes{})", r.done, hms(r.elapsed_s), r.bytes_sent,
                 r.reentry.empty() ? "" : ", after " + std::to_string(r.reentry.size()) + " re-entry commands");
}

void runDryRun(const DryRunCommand& c, bool show_progress) {
    if (c.output.extension() != ".pfm") throw InputError(c.output.string() + ": the as-milled stock is written as PFM; name it *.pfm");
    if (!(c.pixel_mm > 0.0)) throw InputError("--pixel-mm must be positive, got " + std::to_string(c.pixel_mm));
    const planner::Machine m = loadMachine(c.machine);
    const planner::Tool tool = c.tool ? pipeline::readTool(*c.tool) : planner::Tool{};
    std::optional<PlanFrame> frame;
    if (c.plan) frame = readPlanFrame(*c.plan, c.design, m);
    const planner::Stock stock = c.stock ? pipeline::readStock(*c.stock, m) : frame ? frame->stock : planner::Stock{};
    postproc::ReadOptions read;
    read.machine = m;
    const postproc::ParsedProgram program = loadProgram(c.program, read);
    ProgressBar bar(show_progress);
    const pipeline::DryRunOutcome d = pipeline::dryRun(program, m, tool, stock, c.pixel_mm, bar.sink());
    const planner::Heightmap& milled = d.milled;
    nlohmann::json j;
    j["program"] = c.program.string();
    j.update(pipeline::dryRunJson(d));
    std::filesystem::path sidecar = c.output;
    sidecar.replace_extension(".json");
    if (frame) {
        // The as-milled face back in the optics frame, on the design's grid: a Surface
        // that `caustic simulate` reads. The dry run's own figures go beside it.
        const Surface& design = frame->design;
        const planner::Heightmap start(design.nx, design.ny, design.pixel_mm, frame->placement.machine_x0_mm,
                                       frame->placement.machine_y0_mm, 0.0);
        const Surface surface = planner::opticsSurface(machine::milledStock(start, d.moves, tool), frame->placement, design);
        std::filesystem::path report = c.output;
        report.replace_extension(".dry-run.json");
        j["frame"] = "optics";
        j["surface"] = c.output.string();
        j["design"] = frame->design_path.string();
        j.erase("origin_mm");
        j["pixel_mm"] = design.pixel_mm;
        writeSurface(c.output, surface);
        writeFileAtomically(report, j.dump(2) + "\n");
        spdlog::info("dry-run: {} commands, {} moves, simulated {} (link and machine), {:.1f} mm3 removed; wrote the as-milled "
                     "surface {} (optics frame) and {}",
                     program.program.commands.size(), d.moves.size(), hms(d.simulated_time_s), d.removed_mm3, c.output.string(), report.string());
        return;
    }
    FloatMap map;
    map.width = milled.nx;
    map.height = milled.ny;
    map.values.assign(milled.z_mm.begin(), milled.z_mm.end());
    const std::string pfm = encodePfm(map);
    writeFileAtomically(c.output, pfm);
    writeFileAtomically(sidecar, j.dump(2) + "\n");
    spdlog::info("dry-run: {} commands, {} moves, simulated {} (link and machine), {:.1f} mm3 removed; wrote {}, {}",
                 program.program.commands.size(), d.moves.size(), hms(d.simulated_time_s), d.removed_mm3, c.output.string(), sidecar.string());
}

void runDeviceSim(const DeviceSimCommand& c) {
    if (c.dialect != "rml" && c.dialect != "gcode") throw InputError("device-sim: --dialect must be rml or gcode, got " + c.dialect);
    if (c.mute && c.dialect != "rml") throw InputError("device-sim: --mute is for --dialect rml (grbl answers every line)");
    const planner::Machine m = loadMachine(c.machine);
    postproc::ReadOptions read;
    read.machine = m;
    machine::DeviceFaults faults;
    faults.stall_after_commands = c.stall_after;
    faults.error_at_command = c.error_at;
    faults.garbage_after_commands = c.garbage_after;
    std::unique_ptr<machine::Device> owned;
    machine::GrblDevice* grbl = nullptr;
    if (c.dialect == "gcode") {
        machine::GrblDeviceOptions o = grblLimits({}, m, planner::Stock{});
        o.rx_buffer_bytes = c.buffer_bytes.value_or(128);
        o.faults = faults;
        o.faults.error_code = c.error_code.value_or(20);
        auto d = std::make_unique<machine::GrblDevice>(m, o, read);
        grbl = d.get();
        owned = std::move(d);
    } else {
        machine::RolandDeviceOptions o;
        o.buffer_bytes = c.buffer_bytes.value_or(2048);
        o.stop_free_bytes = c.stop_free_bytes;
        o.resume_free_bytes = c.resume_free_bytes;
        o.faults = faults;
        o.faults.error_code = c.error_code.value_or(13);
        o.answers_queries = !c.mute;
        owned = std::make_unique<machine::RolandDevice>(m, o, read);
    }
    machine::Device& device = *owned;
    device.keepMoves(false);
    std::FILE* log = nullptr;
    if (c.log) {
        log = std::fopen(c.log->c_str(), "a");
        if (!log) throw InputError(c.log->string() + ": cannot write the log");
    }
    machine::ServeOptions s;
    s.time_scale = c.time_scale;
    s.idle_exit_s = c.idle_exit_s;
    s.on_executed = [&](const machine::ExecutedCommand& e) {
        if (log) {
            std::fprintf(log, "%s\n", e.text.c_str());
            std::fflush(log);
        }
    };
    long hangups = c.hangup_after >= 0 ? 1 : 0;
    s.hangup_after_commands = c.hangup_after;
    std::string sessions;  // one line per pty, the newest last (a new pty may reuse an old number)
    for (;;) {
        machine::PseudoTerminal pty = machine::openPseudoTerminal();
        sessions += pty.slave_path + "\n";
        writeFileAtomically(c.port_file, sessions);
        machine::TermiosTransport link(pty.master_fd, pty.slave_path, machine::FlowControl::none);
        const machine::ServeEnd end = machine::serveDevice(device, link, s);
        ::close(pty.slave_fd);
        if (end == machine::ServeEnd::hangup && hangups-- > 0) {
            s.hangup_after_commands = -1;
            if (c.power_cut) device.powerCycle();
            continue;
        }
        break;
    }
    if (log) std::fclose(log);
    spdlog::info("device-sim: {} commands executed, {} bytes overflowed, peak buffer {} bytes", device.executed().size(),
                 device.overflowBytes(), device.peakBufferBytes());
    std::fprintf(stderr, "device-sim: peak buffer %zu bytes, overflow %zu bytes%s\n", device.peakBufferBytes(),
                 device.overflowBytes(), grbl && grbl->alarm() ? ", in alarm" : "");
    if (device.overflowBytes() > 0) std::fprintf(stderr, "device-sim: OVERFLOW %zu bytes\n", device.overflowBytes());
}

}  // namespace caustic::cli
