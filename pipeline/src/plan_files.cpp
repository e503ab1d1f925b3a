#include "caustic/pipeline/plan_files.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/hash.h"
#include "caustic/planner/compensate.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/removal.h"
#include "caustic/planner/toolpath_io.h"
#include "caustic/postproc/dialect.h"

namespace caustic::pipeline {
namespace {

// A picture of a heightmap seen from above (+Y up), at most 1024 pixels a
// side: each pixel the lowest z of its block, black at `lo`, white at `hi`.
Image preview(const planner::Heightmap& h, double lo, double hi) {
    const int f = std::max(1, (std::max(h.nx, h.ny) + 1023) / 1024);
    Image img((h.nx + f - 1) / f, (h.ny + f - 1) / f, 0.0f);
    for (int r = 0; r < img.height; ++r)
        for (int c = 0; c < img.width; ++c) {
            double z = std::numeric_limits<double>::infinity();
            for (int j = r * f; j < std::min(h.ny, (r + 1) * f); ++j)
                for (int i = c * f; i < std::min(h.nx, (c + 1) * f); ++i) z = std::min(z, h.at(i, h.ny - 1 - j));
            img.at(c, r) = std::isfinite(z) ? static_cast<float>(std::clamp((z - lo) / (hi - lo), 0.0, 1.0)) : 1.0f;
        }
    return img;
}

nlohmann::json passJson(const planner::ToolpathPass& pass, const planner::PassEstimate& e, const planner::Machine& m) {
    nlohmann::json j;
    j["name"] = pass.name;
    if (!pass.tool.empty()) j["tool"] = pass.tool;
    j["file"] = pass.name + ".ctp";
    j["preview"] = pass.name + ".png";
    j["axis"] = std::string(1, pass.raster_axis);
    j["stepover_mm"] = pass.stepover_mm;
    j["feed_mm_s"] = pass.feed_mm_s;
    j["plunge_feed_mm_s"] = pass.plunge_feed_mm_s;
    j["rapid_mm_s"] = pass.rapid_mm_s;
    j["spindle_rpm"] = pass.spindle_rpm;
    if (m.language == planner::Language::Rml1) j["rml_spindle_code"] = postproc::rmlSpindleCode(m, pass.spindle_rpm);
    j["safe_z_mm"] = pass.safe_z_mm;
    j["layers"] = pass.layer_z_mm;
    j["moves"] = e.moves;
    j["distance_mm"] = e.distance_mm;
    j["cut_mm"] = e.cut_mm;
    j["rapid_mm"] = e.rapid_mm;
    j["time_s"] = e.time_s;
    j["time_h"] = e.time_s / 3600.0;
    j["cut_time_s"] = e.cut_time_s;
    j["program_bytes"] = e.bytes;
    j["link_bytes_s"] = e.link_bytes_s;
    j["peak_link_bytes_s"] = e.peak_link_bytes_s;
    j["link_capacity_bytes_s"] = planner::linkBytesPerSecond(m);
    j["link_limited_time_s"] = e.link_limited_time_s;
    j["link_limited_time_h"] = e.link_limited_time_s / 3600.0;
    return j;
}

// A grid's identity: FNV-1a of its doubles' bytes (this machine's byte order), in hex.
std::string digestOf(const planner::Heightmap& h) {
    const std::string_view bytes(reinterpret_cast<const char*>(h.z_mm.data()), h.z_mm.size() * sizeof(double));
    return fmt::format("{:016x}", fnv1a64(bytes));
}

int marginPixels(double margin_mm, double pixel_mm) {
    return static_cast<int>(std::floor(margin_mm / pixel_mm + 1e-9));  // as planSurface takes it
}

// What the post needs to recompute the compensated path and its path between samples (PlanPath).
nlohmann::json bandCheckJson(const planner::Plan& plan, const planner::PlanOptions& o, const std::string& surface_file,
                             double pixel_mm) {
    nlohmann::json fractions = nlohmann::json::array(), digests = nlohmann::json::array();
    for (const planner::PathBetween& b : plan.compensated_between) {
        fractions.push_back(b.fraction);
        digests.push_back(digestOf(b.z));
    }
    return {{"surface_file", surface_file},
            {"margin_px", marginPixels(o.margin_mm, pixel_mm)},
            {"band_above_mm", o.band.above_mm},
            {"band_below_mm", o.band.below_mm},
            {"between_fractions", fractions},
            {"compensated_fnv1a64", digestOf(plan.compensated)},
            {"between_fnv1a64", digests},
            {"note",
             "`caustic post` recomputes the compensated tip path (and the path between samples at these fractions "
             "of a pixel along the lines) from the surface file (relative to this directory), the tool, the "
             "placement and the stock, checks it against these digests, and measures the band on the program"}};
}

// The lattice fine pass: its lattice, band, chords, and the band measured on the toolpath.
nlohmann::json latticeJson(const planner::Plan& plan, const planner::PlanOptions& o) {
    const planner::LatticeStats& ls = plan.fine_lattice;
    const planner::BandMeasure& b = plan.fine_band;
    return {{"xy_mm", plan.lattice->xy_mm},
            {"z_mm", plan.lattice->z_mm},
            {"band_above_um", o.band.above_mm * 1e3},
            {"band_below_um", o.band.below_mm * 1e3},
            {"path_points_between_samples", plan.compensated_between.size()},
            {"runs", ls.runs},
            {"vertices", ls.vertices},
            {"off_band_vertices", ls.off_band_vertices},
            {"max_line_shift_mm", ls.max_cross_shift_mm},
            {"band_measured",
             {{"max_above_um", b.max_above_mm * 1e3},
              {"max_below_um", b.max_below_mm * 1e3},
              {"line_mm", b.line_mm},
              {"outside_band_mm", b.outside_mm},
              {"moves", b.moves}}},
            {"note",
             "vertices on the machine's lattice joined by the fewest chords inside the band around the compensated "
             "path (computed at every lattice column); off-band vertices: the lowest lattice point not below the "
             "band in a column with none in it, or a chord across such a gap (at most one z step above)"}};
}

// The tool's profile as plan.json records it (its name and conditions do not shape the path).
planner::Tool plannedTool(const nlohmann::json& t, const std::string& what) {
    planner::Tool tool;
    const std::string shape = t.at("shape").get<std::string>();
    if (shape != "cone" && shape != "flat" && shape != "ball")
        throw InputError(what + ": tool shape '" + shape + "' is not cone, flat or ball");
    tool.shape = shape == "cone"   ? planner::CutterShape::Cone
                 : shape == "flat" ? planner::CutterShape::FlatEnd
                                   : planner::CutterShape::BallEnd;
    tool.tip_diameter_mm = t.at("tip_diameter_mm").get<double>();
    tool.shank_diameter_mm = t.at("shank_diameter_mm").get<double>();
    if (tool.shape == planner::CutterShape::Cone)
        tool.cone_angle_rad = t.at("cone_angle_rad").get<double>();
    else
        tool.flute_length_mm = t.at("flute_length_mm").get<double>();
    planner::validate(tool, what + " tool");
    return tool;
}

}  // namespace

void writePlanDirectory(const std::filesystem::path& output, const planner::Plan& plan, const planner::Machine& machine,
                        const planner::Tool& tool, const planner::Stock& stock, const planner::PlanOptions& o,
                        const std::string& surface_name, double surface_pixel_mm,
                        const std::filesystem::path& surface_file) {
    // The files.
    std::filesystem::create_directories(output);
    const std::filesystem::path surface_path =
        surface_file.empty() ? output.parent_path() / surface_name : surface_file;
    const std::string surface_from_plan = std::filesystem::weakly_canonical(surface_path)
                                              .lexically_relative(std::filesystem::weakly_canonical(output))
                                              .generic_string();
    // The previews span the part's own relief.
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (double z : plan.part.z_mm) lo = std::min(lo, z), hi = std::max(hi, z);
    if (!(hi > lo)) hi = lo + 1.0;
    nlohmann::json passes = nlohmann::json::array();
    planner::Point3 at = plan.toolpath.park_mm;
    for (std::size_t k = 0; k < plan.toolpath.passes.size(); ++k) {
        const planner::ToolpathPass& pass = plan.toolpath.passes[k];
        planner::Toolpath one = plan.toolpath;
        one.passes = {pass};
        planner::writeToolpath(output / (pass.name + ".ctp"), one);
        const planner::Heightmap shown = o.simulate ? plan.milled[k] : planner::tipHeights(plan.part, pass, at);
        writePngGrey8(output / (pass.name + ".png"), preview(shown, lo, hi));
        nlohmann::json j = passJson(pass, plan.estimate.passes[k], machine);
        if (pass.name == "fine" && plan.lattice) {
            j["lattice"] = latticeJson(plan, o);
            j["lattice"]["band_check"] = bandCheckJson(plan, o, surface_from_plan, surface_pixel_mm);
        }
        if (o.simulate) {
            const planner::MilledFigures& f = plan.figures[k];
            j["gouge"] = {{"max_mm", f.max_gouge_mm}};
            j["residual"] = {{"max_mm", f.max_residual_mm},
                             {"rms_mm", f.rms_residual_mm},
                             {"reached_fraction", f.reached_fraction},
                             {"predicted_cusp_mm", f.predicted_cusp_mm},
                             {"target", f.target_leave_mm > 0.0 ? "surface + leave" : "surface"}};
            if (f.target_leave_mm > 0.0) j["leave_mm"] = f.target_leave_mm;
        }
        passes.push_back(j);
        at = planner::passEnd(pass, at);
    }
    nlohmann::json out;
    out["surface"] = surface_name;
    out["machine"] = machine.name;
    out["tool"] = {{"name", tool.name},
                   {"shape", tool.shape == planner::CutterShape::Cone      ? "cone"
                             : tool.shape == planner::CutterShape::FlatEnd ? "flat"
                                                                           : "ball"},
                   {"tip_diameter_mm", tool.tip_diameter_mm},
                   {"shank_diameter_mm", tool.shank_diameter_mm}};
    // The exact profile too: the post recomputes the compensated path from it.
    if (tool.shape == planner::CutterShape::Cone) {
        out["tool"]["cone_angle_deg"] = tool.cone_angle_rad * 180.0 / M_PI;
        out["tool"]["cone_angle_rad"] = tool.cone_angle_rad;
    } else {
        out["tool"]["flute_length_mm"] = tool.flute_length_mm;
    }
    if (o.rough_tool)
        out["rough_tool"] = {{"name", o.rough_tool->name},
                             {"shape", o.rough_tool->shape == planner::CutterShape::FlatEnd ? "flat" : "ball"},
                             {"tip_diameter_mm", o.rough_tool->tip_diameter_mm},
                             {"shank_diameter_mm", o.rough_tool->shank_diameter_mm},
                             {"leave_mm", o.rough_tool->draft.leave_mm}};
    out["stock"] = {{"name", stock.name},
                    {"size_mm", {stock.size_x_mm, stock.size_y_mm, stock.thickness_mm}},
                    {"table_mm", {stock.table_x_mm, stock.table_y_mm, stock.table_z_mm}}};
    out["placement"] = {{"machine_x0_mm", plan.placement.machine_x0_mm},
                        {"machine_y0_mm", plan.placement.machine_y0_mm},
                        {"floor_z_mm", plan.placement.floor_z_mm},
                        {"width_mm", plan.placement.width_mm},
                        {"height_mm", plan.placement.height_mm},
                        {"frame",
                         "machine: work origin at the stock's lower-left corner on its top face; "
                         "machineFromOptics = half-turn about X (y mirrored)"}};
    out["settings"] = {{"axis", std::string(1, o.axis)},
                       {"zigzag", o.zigzag},
                       {"tolerance_mm", o.tolerance_mm},
                       {"margin_mm", o.margin_mm},
                       {"pixel_mm", surface_pixel_mm}};
    out["toolpaths"] = nlohmann::json::array();
    for (const auto& p : plan.toolpath.passes) out["toolpaths"].push_back(p.name + ".ctp");
    out["passes"] = passes;
    out["total"] = {{"time_s", plan.estimate.time_s},
                    {"time_h", plan.estimate.time_s / 3600.0},
                    {"distance_mm", plan.estimate.distance_mm},
                    {"cut_mm", plan.estimate.cut_mm},
                    {"link_limited_time_s", plan.estimate.link_limited_time_s},
                    {"link_limited_time_h", plan.estimate.link_limited_time_s / 3600.0}};
    out["estimate_model"] = {{"acceleration_mm_s2", machine.acceleration_mm_s2},
                             {"junction_deviation_mm", machine.junction_deviation_mm},
                             {"note", "trapezoidal velocity model; the EGX-600's acceleration is unverified"}};
    if (plan.touch_off_mm)
        out["touch_off_mm"] = {plan.touch_off_mm->x_mm, plan.touch_off_mm->y_mm, plan.touch_off_mm->z_mm};
    out["max_slope_across_lines"] = plan.max_slope;
    out["timing_s"] = {{"compensate", plan.timings.compensate_s}, {"rough", plan.timings.rough_s},
                       {"draft", plan.timings.draft_s},           {"fine", plan.timings.fine_s},
                       {"estimate", plan.timings.estimate_s},     {"simulate", plan.timings.simulate_s}};
    writeFileAtomically(output / "plan.json", out.dump(2) + "\n");
    for (std::size_t k = 0; k < plan.toolpath.passes.size(); ++k) {
        const planner::PassEstimate& e = plan.estimate.passes[k];
        spdlog::info("{}: {} moves, {:.1f} m cut, {:.2f} h, needs {:.0f} B/s (peak {:.0f}) of {:.0f}{}", e.name,
                     e.moves, e.cut_mm / 1000.0, e.time_s / 3600.0, e.link_bytes_s, e.peak_link_bytes_s,
                     planner::linkBytesPerSecond(machine),
                     o.simulate ? fmt::format(", gouge {:.2e} mm, residual max {:.4f} mm", plan.figures[k].max_gouge_mm,
                                              plan.figures[k].max_residual_mm)
                                : std::string());
    }
    spdlog::info("wrote {}", output.string());
}

planner::Toolpath readPlanToolpath(const std::filesystem::path& dir) {
    planner::Toolpath out;
    bool any = false;
    for (const char* name : {"rough.ctp", "rest.ctp", "draft.ctp", "fine.ctp"}) {
        if (!std::filesystem::exists(dir / name)) continue;
        planner::Toolpath t = planner::readToolpath(dir / name);
        if (!any) {
            out = t;
            any = true;
        } else {
            for (auto& p : t.passes) out.passes.push_back(std::move(p));
        }
    }
    if (!any)
        throw InputError(dir.string() + ": no rough.ctp, rest.ctp, draft.ctp or fine.ctp (not a plan directory?)");
    return out;
}

std::optional<PlanPath> recomputePlanPath(const std::filesystem::path& dir, const nlohmann::json& j,
                                          const planner::Stock& stock,
                                          const std::optional<std::filesystem::path>& surface_arg,
                                          std::string& unchecked) {
    const std::string what = (dir / "plan.json").string();
    try {
        const nlohmann::json* fine = nullptr;
        if (j.contains("passes"))
            for (const auto& p : j.at("passes"))
                if (p.value("name", "") == "fine" && p.contains("lattice")) fine = &p;
        if (!fine) return std::nullopt;
        const nlohmann::json& lattice = fine->at("lattice");
        if (!lattice.contains("band_check")) {
            unchecked = what +
                        ": an older plan that does not record what the band check needs: posted without checking the "
                        "fine pass's band (re-plan to check it)";
            return std::nullopt;
        }
        const nlohmann::json& bc = lattice.at("band_check");
        const std::filesystem::path file = surface_arg ? *surface_arg : dir / bc.at("surface_file").get<std::string>();
        std::error_code ec;
        if (!std::filesystem::exists(file, ec))
            throw InputError(what + ": the fine pass was planned on " + file.string() +
                             ", which is not there: give --surface, or --no-band-check to post without the check");
        const Surface surface = readSurface(file);
        checkSurface(surface, file.string());
        auto notPlanned = [&](const std::string& why) {
            return InputError(file.string() + " is not the surface " + what + " was planned on (" + why +
                              "): give the right --surface, or --no-band-check");
        };
        const nlohmann::json& pl = j.at("placement");
        if (surface.pixel_mm != j.at("settings").at("pixel_mm").get<double>() ||
            surface.widthMm() != pl.at("width_mm").get<double>() ||
            surface.heightMm() != pl.at("height_mm").get<double>())
            throw notPlanned("another size or pixel");
        // The tool's profile, the placement and the part as planSurface made them.
        const planner::Tool tool = plannedTool(j.at("tool"), what);
        planner::PartPlacement placement = planner::placePart(surface, stock);
        placement.machine_x0_mm = pl.at("machine_x0_mm").get<double>();
        placement.machine_y0_mm = pl.at("machine_y0_mm").get<double>();
        placement.floor_z_mm = pl.at("floor_z_mm").get<double>();
        const int margin_px = bc.at("margin_px").get<int>();
        if (margin_px < 0) throw InputError(what + ": band_check margin_px must be >= 0");
        const auto fractions = bc.at("between_fractions").get<std::vector<double>>();
        const nlohmann::json& digests = bc.at("between_fnv1a64");
        if (fractions.size() > 32)  // at most 16 lattice columns a pixel and the tip's two edges
            throw InputError(what + ": band_check lists " + std::to_string(fractions.size()) +
                             " fractions between samples, more than 32");
        if (digests.size() != fractions.size())
            throw InputError(what + ": band_check lists " + std::to_string(fractions.size()) + " fractions but " +
                             std::to_string(digests.size()) + " digests");
        for (const double f : fractions)
            if (!(f > 0.0 && f < 1.0))
                throw InputError(what + ": band_check's fractions between samples must be in (0, 1)");
        const planner::Heightmap part = planner::machineHeightmap(surface, placement, margin_px, &stock);

        PlanPath out;
        out.axis = fine->at("axis").get<std::string>() == "y" ? 'y' : 'x';
        out.band = {bc.at("band_above_mm").get<double>(), bc.at("band_below_mm").get<double>()};
        auto differs = [&](const planner::Heightmap& h, const nlohmann::json& digest, const std::string& grid) {
            if (digestOf(h) != digest.get<std::string>()) throw notPlanned("the " + grid + " differs from the plan's");
        };
        out.compensated = planner::compensate(part, planner::makeFootprint(tool, surface.pixel_mm));
        differs(out.compensated, bc.at("compensated_fnv1a64"), "compensated path");
        for (std::size_t k = 0; k < fractions.size(); ++k) {
            out.between.push_back({fractions[k], planner::compensateBetween(part, tool, out.axis, fractions[k])});
            differs(out.between.back().z, digests[k], "path between samples");
        }
        return out;
    } catch (const nlohmann::json::exception& e) {
        throw InputError(what + ": " + e.what());
    }
}

}  // namespace caustic::pipeline
