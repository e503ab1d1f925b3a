#include "caustic/pipeline/dry_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"
#include "caustic/machine/device.h"
#include "caustic/machine/device_link.h"
#include "caustic/machine/grbl_device.h"
#include "caustic/machine/roland_device.h"
#include "caustic/machine/streamer.h"
#include "caustic/planner/machine.h"
#include "caustic/postproc/post_options.h"

namespace caustic::pipeline {
namespace {

// The simulated mill of a language: grbl's own 128-byte buffer with character
// counting, limited to the envelope around the stock; or a Roland with a buffer
// that never fills (the link's speed is what matters here, not the handshake).
std::unique_ptr<machine::Device> simulatedMill(postproc::Language language, const planner::Machine& m,
                                               const planner::Stock& stock, const postproc::ReadOptions& read) {
    if (language == postproc::Language::Gcode) {
        machine::GrblDeviceOptions o;
        o.limits_mm = postproc::envelopeInWorkFrame(m, stock);
        o.floor_z_mm = -stock.thickness_mm;
        return std::make_unique<machine::GrblDevice>(m, o, read);
    }
    machine::RolandDeviceOptions o;
    o.buffer_bytes = 1 << 20;
    return std::make_unique<machine::RolandDevice>(m, o, read);
}

}  // namespace

DryRunOutcome dryRun(const postproc::ParsedProgram& program, const planner::Machine& m, const planner::Tool& tool,
                     const planner::Stock& stock, double pixel_mm, const ProgressSink& progress,
                     const planner::Heightmap* from) {
    if (!(pixel_mm > 0.0)) throw InputError("--pixel-mm must be positive, got " + std::to_string(pixel_mm));
    postproc::ReadOptions read;
    read.machine = m;
    const int nx = static_cast<int>(std::ceil(stock.size_x_mm / pixel_mm - 1e-9));
    const int ny = static_cast<int>(std::ceil(stock.size_y_mm / pixel_mm - 1e-9));
    if (static_cast<double>(nx) * ny > 4e8)
        throw InputError("--pixel-mm " + std::to_string(pixel_mm) + " makes too many pixels");

    const std::unique_ptr<machine::Device> device = simulatedMill(program.program.language, m, stock, read);
    machine::SimulatedLink link(*device, planner::linkBytesPerSecond(m));
    machine::StreamOptions o;
    o.progress = [&](const machine::StreamProgress& p) {
        progress.report(
            "dry-run", p.total ? double(p.done) / p.total : 1.0,
            std::to_string(p.done) + "/" + std::to_string(p.total) + " done, ETA " + hms(p.eta_s) + " (machine)");
    };
    const machine::StreamResult r = machine::streamProgram(program, link, m, read, o);
    progress.done();
    const auto& executed = device->executed();

    DryRunOutcome out;
    const planner::Heightmap uncut(nx, ny, pixel_mm, 0.0, 0.0, 0.0);
    if (from && !from->sameGrid(uncut))
        throw std::logic_error("dryRun: the earlier program's stock is on another grid");
    const planner::Heightmap& start = from ? *from : uncut;
    out.milled = machine::milledStock(start, device->moves(), tool);
    out.moves = device->moves();
    out.pixel_mm = pixel_mm;
    out.stock = stock;
    out.tool = tool.name;
    out.language = program.program.language;
    out.commands = program.program.commands.size();
    out.simulated_time_s = r.elapsed_s;
    out.machine_time_s = executed.empty() ? 0.0 : executed.back().end_s - executed.front().start_s;
    for (std::size_t k = 0; k < out.milled.z_mm.size(); ++k)
        out.removed_mm3 += (start.z_mm[k] - out.milled.z_mm[k]) * pixel_mm * pixel_mm;
    out.overflow_bytes = device->overflowBytes();
    out.peak_buffer_bytes = device->peakBufferBytes();
    return out;
}

std::vector<DryRunOutcome> dryRunJob(const std::vector<const postproc::ParsedProgram*>& programs,
                                     const planner::Machine& m, const std::vector<planner::Tool>& tools,
                                     const planner::Stock& stock, double pixel_mm, const ProgressSink& progress) {
    if (tools.size() != programs.size()) throw std::logic_error("dryRunJob: one tool per program");
    std::vector<DryRunOutcome> runs;
    runs.reserve(programs.size());
    for (std::size_t k = 0; k < programs.size(); ++k)
        runs.push_back(dryRun(*programs[k], m, tools[k], stock, pixel_mm, progress, k ? &runs.back().milled : nullptr));
    return runs;
}

OpticsFace sweptOpticsFace(const std::vector<postproc::CanonicalMove>& moves, const planner::Tool& tool,
                           const planner::PartPlacement& placement, const Surface& design,
                           const planner::NodeGrid& grid, const planner::SweptFaceOptions& options,
                           const planner::Heightmap* floor, const ProgressSink& progress) {
    const auto start = std::chrono::steady_clock::now();
    const int tile = std::max(options.tile_px, 8);
    const double tiles = double((grid.nx + tile - 1) / tile) * ((grid.ny + tile - 1) / tile);
    std::mutex report;  // the sink is called from several threads at once
    long done = 0;
    OpticsFace out{planner::opticsFaceShell(grid, placement, design), {}, 0.0};
    // The floor's pixel holding a node (clamped: the face lies inside the stock the floor covers).
    auto floorAt = [&](int i, int j) {
        const int fi =
            std::clamp(static_cast<int>(std::floor((grid.xMm(i) - floor->x0_mm) / floor->pixel_mm)), 0, floor->nx - 1);
        const int fj =
            std::clamp(static_cast<int>(std::floor((grid.yMm(j) - floor->y0_mm) / floor->pixel_mm)), 0, floor->ny - 1);
        return floor->at(fi, fj);
    };
    out.stats = machine::milledFace(moves, tool, grid, options, [&](int i0, int j0, int w, int h, const double* z) {
        std::vector<double> lowest;  // only with a floor: the tile is the face as it comes
        if (floor) {
            lowest.assign(z, z + static_cast<std::size_t>(w) * h);
            for (int j = 0; j < h; ++j)
                for (int i = 0; i < w; ++i) {
                    double& v = lowest[static_cast<std::size_t>(j) * w + i];
                    v = std::min(v, floorAt(i0 + i, j0 + j));
                }
        }
        planner::setFaceTile(out.face, placement, i0, j0, w, h, floor ? lowest.data() : z);
        const std::lock_guard<std::mutex> lock(report);
        ++done;
        progress.report("as-milled face", double(done) / tiles, std::to_string(done) + " tiles");
    });
    progress.done();
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
}

DryRunTotals dryRunTotals(const std::vector<DryRunOutcome>& runs) {
    DryRunTotals t;
    for (const DryRunOutcome& r : runs) {
        t.commands += r.commands;
        t.moves += r.moves.size();
        t.simulated_time_s += r.simulated_time_s;
        t.machine_time_s += r.machine_time_s;
        t.removed_mm3 += r.removed_mm3;
    }
    return t;
}

nlohmann::json dryRunJobJson(const std::vector<DryRunOutcome>& runs, const std::vector<std::string>& files) {
    if (runs.empty() || files.size() != runs.size()) throw std::logic_error("dryRunJobJson: one file per program");
    nlohmann::json j = dryRunJson(runs.back());
    j["tool"] = nlohmann::json::array();
    j["programs"] = nlohmann::json::array();
    for (std::size_t k = 0; k < runs.size(); ++k) {
        nlohmann::json e = dryRunJson(runs[k]);
        for (const char* key : {"frame", "pixel_mm", "origin_mm", "stock"}) e.erase(key);
        e["program"] = files[k];
        j["programs"].push_back(e);
        j["tool"].push_back(runs[k].tool);
    }
    const DryRunTotals t = dryRunTotals(runs);
    j["commands"] = t.commands;
    j["moves"] = t.moves;
    j["simulated_time_s"] = t.simulated_time_s;
    j["machine_time_s"] = t.machine_time_s;
    j["removed_mm3"] = t.removed_mm3;
    j["tool_changes"] = runs.size() - 1;
    return j;
}

nlohmann::json dryRunJson(const DryRunOutcome& d) {
    nlohmann::json j;
    j["frame"] = "machine";
    j["pixel_mm"] = d.pixel_mm;
    j["origin_mm"] = {0.0, 0.0};
    j["stock"] = {{"name", d.stock.name}, {"size_mm", {d.stock.size_x_mm, d.stock.size_y_mm}}, {"top_z_mm", 0.0}};
    j["tool"] = d.tool;
    j["commands"] = d.commands;
    j["language"] = planner::toString(d.language);
    j["moves"] = d.moves.size();
    j["simulated_time_s"] = d.simulated_time_s;
    j["machine_time_s"] = d.machine_time_s;
    j["removed_mm3"] = d.removed_mm3;
    j["overflow_bytes"] = d.overflow_bytes;
    j["peak_buffer_bytes"] = d.peak_buffer_bytes;
    return j;
}

}  // namespace caustic::pipeline
