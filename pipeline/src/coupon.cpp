#include "caustic/pipeline/coupon.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "caustic/core/decomposition/gaussian_mixture.h"
#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/lens/lens_assembly.h"
#include "caustic/core/lens/micropatch.h"
#include "caustic/core/lens/target.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"
#include "caustic/pipeline/dry_run.h"
#include "caustic/pipeline/plan_files.h"
#include "caustic/planner/frame.h"

namespace caustic::pipeline {
namespace {

namespace fs = std::filesystem;

// Where the pieces go in the block (machine frame, mm from the work origin at
// its lower-left corner): the patches' footprint corner, and below it (clear of
// the fine pass's moat) the groove and the ramp.
const Eigen::Vector2d kPartMm(5.0, 9.0);
constexpr double kGrooveY = 6.0, kGrooveX0 = 5.0, kGrooveX1 = 15.0;
constexpr double kRampY = 3.0, kRampX0 = 5.0, kRampX1 = 25.0, kRampTopMm = 0.20;
constexpr double kTopClearanceMm = 0.2;  // the patches' highest point under the block's top
constexpr double kWallPixelMm = 0.1;     // the expected picture's pixel: 254 DPI

Eigen::Matrix2d rotatedCov(double deg, double s1, double s2) {
    const double a = deg * M_PI / 180.0;
    Eigen::Matrix2d r;
    r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
    return r * Eigen::Vector2d(s1 * s1, s2 * s2).asDiagonal() * r.transpose();
}

// The axis-aligned half-extent of a kernel cut at k sigma along its own axes.
Eigen::Vector2d halfExtent(const Gaussian& g, double k) {
    // The minor axis is the major one turned 90 degrees: |minor.x| = |major.y| and the other way round.
    const SymmetricEigen2 e = eigenSymmetric2(g.cov_mm2);
    const double major = std::sqrt(e.lambda_max), minor = std::sqrt(e.lambda_min);
    const double cx = std::abs(e.major.x()), cy = std::abs(e.major.y());
    return k * Eigen::Vector2d(cx * major + cy * minor, cy * major + cx * minor);
}

// The three patches side by side on one surface, designed on `base_mm`.
Surface patchesSurface(const std::vector<CouponSpot>& spots, const AssemblyOptions& a, double base_mm) {
    MicropatchOptions mo = micropatchOptions(a);
    mo.base_thickness_mm = base_mm;
    const int n = mo.facets;
    const int count = static_cast<int>(spots.size());
    Surface s =
        makeSlab(count * n, n, a.patch_mm / n, 0.0, Eigen::Vector2d(-0.5 * count * a.patch_mm, -0.5 * a.patch_mm));
    s.ior = a.optics.ior;
    s.distance_mm = a.optics.distance_mm;
    s.reflective = a.optics.reflective;
    s.base_thickness_mm = base_mm;
    for (int k = 0; k < count; ++k) {
        const Micropatch p = designMicropatch(spots[k].kernel, spots[k].patch_centre_mm, mo);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) s.at(k * n + i, j) = p.surface.at(i, j);
    }
    return s;
}

std::pair<float, float> thicknessRange(const Surface& s) {
    const auto [lo, hi] = std::minmax_element(s.thickness_mm.begin(), s.thickness_mm.end());
    return {*lo, *hi};
}

const planner::TestCut& cut(const Coupon& k, const char* name) {
    for (const planner::TestCut& c : k.cuts)
        if (c.name == name) return c;
    throw std::logic_error(std::string("the coupon has no ") + name);
}

double deg(double rad) { return rad * 180.0 / M_PI; }

}  // namespace

Coupon designCoupon(const DesignJob& job, const MillSetup& mill, const CouponOptions& options) {
    Coupon k;
    k.options = options;
    k.mill = mill;
    const planner::Tool& tool = mill.tool;
    const planner::Stock& stock = mill.stock;
    if (tool.shape != planner::CutterShape::Cone)
        throw InputError("the coupon measures a cone cutter; the tool '" + tool.name + "' is not a cone");
    if (stock.size_x_mm < kCouponStockXMm || stock.size_y_mm < kCouponStockYMm)
        throw InputError(
            fmt::format("the coupon needs a block of at least {:.0f} x {:.0f} mm; the stock '{}' is {:.0f} x {:.0f} mm",
                        kCouponStockXMm, kCouponStockYMm, stock.name, stock.size_x_mm, stock.size_y_mm));
    if (!(options.groove_depth_mm > 0.0) || !(options.ramp_rise_mm > 0.0))
        throw InputError("the coupon's groove depth and ramp rise must be > 0 mm");

    // Three patches in a row along x, centred on the axis, each throwing one
    // kernel: round, tall and tilted; sizes and offsets scale with the
    // distance. The tall spot is long across the row: a patch throws its
    // spot's tails from its own edges, and the edges it shares with a
    // neighbour (a step in height, a slope the cone cannot cut) scatter what
    // they throw; along the row that would take 10 % off a long spot's variance.
    const AssemblyOptions& a = job.assembly;
    const double f = a.optics.distance_mm / 250.0, pa = a.patch_mm;
    k.truncation_sigmas = a.truncation_sigmas;
    k.spots = {{"round", {-pa, 0.0}, {1.0 / 3, {-20.0 * f, 0.0}, rotatedCov(0.0, 2.0 * f, 2.0 * f)}},
               {"tall", {0.0, 0.0}, {1.0 / 3, {0.0, 16.0 * f}, rotatedCov(0.0, 1.5 * f, 4.0 * f)}},
               {"tilted", {pa, 0.0}, {1.0 / 3, {20.0 * f, -8.0 * f}, rotatedCov(45.0, 3.0 * f, 1.2 * f)}}};
    // Designed on the base that puts the highest point just under the block's
    // top (little to rough out). The base is part of the design, not a constant
    // added after: the light leaves the glass at z = -T, so a thicker lens sits
    // nearer its wall. The relief barely changes with the base; checked after.
    const auto [lo0, hi0] = thicknessRange(patchesSurface(k.spots, a, a.base_thickness_mm));
    const double base = a.base_thickness_mm + (stock.thickness_mm - kTopClearanceMm - hi0);
    if (base < 0.5)
        throw InputError(fmt::format(
            "the stock '{}' ({:.1f} mm) is too thin for the coupon's {:.2f} mm of relief on 0.5 mm of glass",
            stock.name, stock.thickness_mm, hi0 - lo0));
    k.surface = patchesSurface(k.spots, a, base);
    const float top = thicknessRange(k.surface).second;
    if (top > stock.thickness_mm - 0.5 * kTopClearanceMm)
        throw InputError(fmt::format("the coupon's patches reach {:.3f} mm, above the stock's top less {:.2f} mm", top,
                                     0.5 * kTopClearanceMm));

    const MillJob& mj = job.mill;
    k.plan_options.axis = mj.axis[0];
    k.plan_options.zigzag = !mj.one_way;
    k.plan_options.tolerance_mm = mj.tolerance_mm;
    k.plan_options.lattice_fine = mj.lattice;
    k.plan_options.band = {mj.band_above_um * 1e-3, mj.band_below_um * 1e-3};
    k.plan_options.margin_mm = mj.margin_mm;
    k.plan_options.offset_mm = kPartMm;
    k.plan_options.simulate = false;
    k.plan = planner::planSurface(k.surface, mill.machine, tool, stock, k.plan_options, "the coupon");

    const double g = options.groove_depth_mm;
    k.cuts = {{"groove", {kGrooveX0, kGrooveY, -g}, {kGrooveX1, kGrooveY, -g}},
              {"ramp", {kRampX0, kRampY, -kRampTopMm}, {kRampX1, kRampY, -(kRampTopMm + options.ramp_rise_mm)}}};
    (void)planner::grooveWidthMm(tool, g);  // a groove the cone can cut
    k.toolpath = k.plan.toolpath;
    k.toolpath.passes.push_back(planner::testCutsPass(k.cuts, tool, mill.machine, 0.0));
    planner::checkToolpathFits(k.toolpath, stock, mill.machine);
    k.estimate = planner::estimateTime(k.toolpath, mill.machine);
    k.rml = post(k.toolpath, mill.machine, stock, postproc::Language::Rml1);
    k.gcode = post(k.toolpath, mill.machine, stock, postproc::Language::Gcode);

    // The wall window: every spot's support and the axis, rounded out to 5 mm.
    Eigen::Vector2d wlo(-2.0, -2.0), whi(2.0, 2.0);
    for (const CouponSpot& s : k.spots) {
        const Eigen::Vector2d e = halfExtent(s.kernel, a.truncation_sigmas) + Eigen::Vector2d::Constant(5.0);
        wlo = wlo.cwiseMin(s.kernel.mean_mm - e), whi = whi.cwiseMax(s.kernel.mean_mm + e);
    }
    wlo = (wlo / 5.0).array().floor() * 5.0, whi = (whi / 5.0).array().ceil() * 5.0;
    TraceOptions& t = k.trace_options;
    t.photons = options.photons;
    t.seed = job.simulate_seed;
    t.normals = job.simulate_normals;
    t.point_light = a.optics.light.point;
    t.light_mm = a.optics.light.position_mm;
    t.wall.origin_mm = wlo;
    t.wall.pixel_mm = kWallPixelMm;
    t.wall.nx = static_cast<int>(std::lround((whi.x() - wlo.x()) / kWallPixelMm));
    t.wall.ny = static_cast<int>(std::lround((whi.y() - wlo.y()) / kWallPixelMm));
    return k;
}

Image couponWallPicture(const Coupon& k, const TraceResult& t, double white) {
    const WallGrid& w = t.wall;
    Image img = encodeForDisplay(t.irradiance, white > 0.0 ? white : maxValue(t.irradiance));
    for (float& v : img.pixels) v = 1.0f - v;
    auto bar = [&](double x0, double y0, double x1, double y1) {  // 0.3 mm wide, black, wall coordinates
        for (int r = 0; r < img.height; ++r)
            for (int c = 0; c < img.width; ++c) {
                const double x = w.origin_mm.x() + (c + 0.5) * w.pixel_mm;
                const double y = w.origin_mm.y() + w.heightMm() - (r + 0.5) * w.pixel_mm;
                if (x >= x0 - 0.15 && x <= x1 + 0.15 && y >= y0 - 0.15 && y <= y1 + 0.15)
                    img.pixels[static_cast<std::size_t>(r) * img.width + c] = 0.0f;
            }
    };
    for (const CouponSpot& s : k.spots) {
        const Eigen::Vector2d m = s.kernel.mean_mm, e = halfExtent(s.kernel, k.truncation_sigmas);
        bar(m.x() - e.x() - 4.0, m.y(), m.x() - e.x() - 1.0, m.y());
        bar(m.x() + e.x() + 1.0, m.y(), m.x() + e.x() + 4.0, m.y());
        bar(m.x(), m.y() - e.y() - 4.0, m.x(), m.y() - e.y() - 1.0);
        bar(m.x(), m.y() + e.y() + 1.0, m.x(), m.y() + e.y() + 4.0);
    }
    bar(-2.0, 0.0, 2.0, 0.0);
    bar(0.0, -2.0, 0.0, 2.0);
    const double bx = w.origin_mm.x() + 2.0, by = w.origin_mm.y() + 2.0;
    bar(bx, by, bx + 10.0, by);
    return viewerFromWall(img, k.surface.reflective);
}

Surface couponMilledSurface(const Coupon& k, double mechanical_step_z_mm, double pixel_mm) {
    planner::SweptFaceOptions o;
    o.mechanical_step_mm = mechanical_step_z_mm;
    const planner::NodeGrid grid = planner::latticeFaceGrid(k.plan.placement, pixel_mm);
    return sweptOpticsFace(k.rml.parsed.moves, k.mill.tool, k.plan.placement, k.surface, grid, o).face;
}

std::vector<double> spotLightKept(const Coupon& k, const TraceResult& t) {
    const WallGrid& w = t.wall;
    double weights = 0.0;
    for (const CouponSpot& s : k.spots) weights += s.kernel.weight;
    std::vector<double> kept;
    for (const CouponSpot& s : k.spots) {
        const Eigen::Matrix2d inv = s.kernel.cov_mm2.inverse();
        const double k2 = k.truncation_sigmas * k.truncation_sigmas;
        double inside = 0.0;
        for (int r = 0; r < t.irradiance.height; ++r)
            for (int c = 0; c < t.irradiance.width; ++c) {
                const Eigen::Vector2d d = Eigen::Vector2d(w.origin_mm.x() + (c + 0.5) * w.pixel_mm,
                                                          w.origin_mm.y() + w.heightMm() - (r + 0.5) * w.pixel_mm) -
                                          s.kernel.mean_mm;
                if (d.dot(inv * d) <= k2)
                    inside += t.irradiance.pixels[static_cast<std::size_t>(r) * t.irradiance.width + c];
            }
        // Irradiance times pixel area is power (mm² of flat-face irradiance 1).
        kept.push_back(inside * w.pixel_mm * w.pixel_mm / (t.accounting.traced_power * s.kernel.weight / weights));
    }
    return kept;
}

CouponPrediction predictCoupon(const Coupon& k) {
    CouponPrediction p;
    p.unit_mm = planner::programStepMm(k.mill.machine, planner::Language::Rml1);
    p.designed = tracePhotons(k.surface, k.trace_options);
    p.milled_path = tracePhotons(couponMilledSurface(k, 0.0), k.trace_options);
    p.milled_unit = tracePhotons(couponMilledSurface(k, p.unit_mm), k.trace_options);
    p.kept_designed = spotLightKept(k, p.designed);
    p.kept_path = spotLightKept(k, p.milled_path);
    p.kept_unit = spotLightKept(k, p.milled_unit);
    return p;
}

nlohmann::json couponJson(const Coupon& k, const CouponPrediction& p) {
    const planner::Tool& tool = k.mill.tool;
    const planner::TestCut &groove = cut(k, "groove"), &ramp = cut(k, "ramp");
    const WallGrid& w = k.trace_options.wall;
    nlohmann::json j;
    j["machine"] = k.mill.machine.name;
    j["tool"] = tool.name;
    j["stock"] = k.mill.stock.name;
    j["distance_mm"] = k.surface.distance_mm;
    j["estimated_s"] = k.estimate.time_s;
    j["rml_estimated_s"] = k.rml.estimate.time_s;
    j["gcode_estimated_s"] = k.gcode.estimate.time_s;
    j["patches_mm"] = {{"x0", k.plan.placement.machine_x0_mm},
                       {"y0", k.plan.placement.machine_y0_mm},
                       {"width", k.surface.widthMm()},
                       {"height", k.surface.heightMm()}};
    j["wall"] = {
        {"origin_mm", {w.origin_mm.x(), w.origin_mm.y()}}, {"pixel_mm", w.pixel_mm}, {"size_px", {w.nx, w.ny}}};
    for (std::size_t n = 0; n < k.spots.size(); ++n) {
        const CouponSpot& s = k.spots[n];
        j["spots"].push_back(
            {{"name", s.name},
             {"patch_centre_mm", {s.patch_centre_mm.x(), s.patch_centre_mm.y()}},
             {"mean_mm", {s.kernel.mean_mm.x(), s.kernel.mean_mm.y()}},
             {"cov_mm2", {s.kernel.cov_mm2(0, 0), s.kernel.cov_mm2(0, 1), s.kernel.cov_mm2(1, 1)}},
             {"light_kept",
              {{"designed", p.kept_designed[n]}, {"milled_path", p.kept_path[n]}, {"milled_unit", p.kept_unit[n]}}}});
    }
    j["prediction"] = {{"milled_unit_mm", p.unit_mm}, {"face_pixel_mm", 0.01}, {"photons", k.trace_options.photons}};
    j["groove"] = {{"from_mm", {groove.from_mm.x_mm, groove.from_mm.y_mm}},
                   {"to_mm", {groove.to_mm.x_mm, groove.to_mm.y_mm}},
                   {"depth_mm", -groove.from_mm.z_mm},
                   {"expected_width_mm", planner::grooveWidthMm(tool, -groove.from_mm.z_mm)},
                   {"cone_angle_deg", deg(tool.cone_angle_rad)}};
    j["ramp"] = {{"from_mm", {ramp.from_mm.x_mm, ramp.from_mm.y_mm}},
                 {"to_mm", {ramp.to_mm.x_mm, ramp.to_mm.y_mm}},
                 {"from_depth_mm", -ramp.from_mm.z_mm},
                 {"to_depth_mm", -ramp.to_mm.z_mm},
                 {"mechanical_step_z_mm", k.mill.machine.mechanical_step_z_mm}};
    return j;
}

std::string couponPage(const Coupon& k, const CouponPrediction& p) {
    const planner::Machine& m = k.mill.machine;
    const planner::Tool& tool = k.mill.tool;
    const planner::TestCut &groove = cut(k, "groove"), &ramp = cut(k, "ramp");
    const planner::PartPlacement& pl = k.plan.placement;
    const WallGrid& w = k.trace_options.wall;
    const double depth = -groove.from_mm.z_mm, tip = tool.tip_diameter_mm;
    const double rise = ramp.from_mm.z_mm - ramp.to_mm.z_mm, len = ramp.to_mm.x_mm - ramp.from_mm.x_mm;
    const double unit = planner::programStepMm(m, planner::Language::Rml1);

    std::string md = fmt::format("# Test coupon: {} with the {}\n\n", m.name, tool.name);
    md += fmt::format(
        "Cut `coupon.rml` (RML-1; `coupon.nc` is the same job in G-code) into the block '{}', the work origin at its "
        "lower-left corner on its top face, as for a lens. It takes about **{}** (the program's estimate: draft and "
        "fine pass over three {:.1f} mm patches, then the groove and the ramp).\n\n",
        k.mill.stock.name, hms(k.rml.estimate.time_s), k.surface.heightMm());
    md += "| piece | where (machine frame, mm from the work origin) | what it measures |\n| --- | --- | --- |\n";
    md += fmt::format("| three patches | x {:.1f} to {:.1f}, y {:.1f} to {:.1f} | the optics: three known spots |\n",
                      pl.machine_x0_mm, pl.machine_x0_mm + pl.width_mm, pl.machine_y0_mm,
                      pl.machine_y0_mm + pl.height_mm);
    md += fmt::format("| groove | y = {:.1f}, x {:.0f} to {:.0f}, {:.2f} mm deep | the cutter's cone angle |\n",
                      groove.from_mm.y_mm, groove.from_mm.x_mm, groove.to_mm.x_mm, depth);
    md += fmt::format(
        "| ramp | y = {:.1f}, x {:.0f} to {:.0f}, {:.2f} to {:.2f} mm deep in one straight move | the "
        "machine's mechanical step in Z |\n\n",
        ramp.from_mm.y_mm, ramp.from_mm.x_mm, ramp.to_mm.x_mm, -ramp.from_mm.z_mm, -ramp.to_mm.z_mm);

    md += "## 1. The spots\n\n";
    md += fmt::format(
        "Print `wall-1to1.png` at 100 % (it carries its scale: {:.0f} DPI, {:.0f} x {:.0f} mm; check the 10 mm bar in "
        "its lower-left corner with a ruler) and fix it to the wall. Cover the block with black tape or card except "
        "the patches (the rest of the block lets the light straight through). Hold it {:.0f} mm from the wall, its "
        "flat "
        "face toward the light (the sun, or a small lamp far away) and its milled face toward the wall, the groove and "
        "the ramp at the top: from behind the block, looking at the wall, the work origin's corner is at the top left. "
        "The printed cross goes where the light through the middle patch would go with no patch (the block's axis). "
        "Each patch throws one Gaussian spot (optics frame on the wall, mm; the ticks on the print point at each "
        "centre from outside the spot):\n\n",
        25.4 / w.pixel_mm, w.widthMm(), w.heightMm(), k.surface.distance_mm);
    md +=
        "| spot | patch centre | spot centre | sigma along its axes | major axis |\n| --- | --- | --- | --- | --- |\n";
    for (const CouponSpot& s : k.spots) {
        const SymmetricEigen2 es = eigenSymmetric2(s.kernel.cov_mm2);
        const Eigen::Vector2d major = es.major;
        const bool round = es.lambda_max - es.lambda_min < 1e-9 * es.lambda_max;
        md += fmt::format(
            "| {} | ({:.1f}, {:.1f}) | ({:.1f}, {:.1f}) | {:.2f} x {:.2f} | {} |\n", s.name, s.patch_centre_mm.x(),
            s.patch_centre_mm.y(), s.kernel.mean_mm.x(), s.kernel.mean_mm.y(), std::sqrt(es.lambda_max),
            std::sqrt(es.lambda_min),
            round ? std::string("any")
                  : fmt::format("{:.0f} deg", std::fmod(deg(std::atan2(major.y(), major.x())) + 180.0, 180.0)));
    }
    md += fmt::format(
        "\nThe share of each patch's light inside its spot (the kernel's {0:.0f}-sigma ellipse), traced through the "
        "designed surface and through the face the program cuts (swept exactly, on the lattice at 0.01 mm) with a "
        "continuous Z and with a Z that stands only on RML-1's {1:.3f} mm; `wall-as-milled-path.png` and "
        "`wall-as-milled-unit.png` are those two walls, on the print's scale and white:\n\n"
        "| spot | designed | cut, continuous Z | cut, Z on {1:.3f} mm |\n| --- | --- | --- | --- |\n",
        k.truncation_sigmas, p.unit_mm);
    for (std::size_t n = 0; n < k.spots.size(); ++n)
        md += fmt::format("| {} | {:.2f} | {:.2f} | {:.2f} |\n", k.spots[n].name, p.kept_designed[n], p.kept_path[n],
                          p.kept_unit[n]);
    md +=
        "\nThe cut loses light because today's fine pass rounds its vertices up to the 0.01 mm lattice, 0 to 15 um "
        "above the compensated path from vertex to vertex (docs/machining.md \"Cutting on a lattice\"); a Z that "
        "stands only on its unit leaves flat treads that throw their light straight on, a bright rectangle on the "
        "cross. The machine file's finer step is not traced: its treads are finer than the face's 0.01 mm and a few "
        "wavelengths tall, where rays are the wrong model. If the real spots look like `wall-as-milled-path.png`, "
        "the model of the cut holds; like `wall-as-milled-unit.png`, the machine stands on its unit (the ramp says "
        "the same); sharper than the first, the model is pessimistic.\n";
    md +=
        "\nWhat the spots say:\n\n"
        "- **Sharp and on the marks:** the fine pass cut the surface the simulation assumes.\n"
        "- **On the marks but larger, or with a halo or streaks:** the surface is rough at the scale of the fine "
        "pass (its path on the lattice, the mechanical step): compare the ramp below. Sunlight alone blurs each "
        "spot by about 2.3 mm at 250 mm (the sun's 0.53 deg); a small lamp far away blurs it less.\n"
        "- **Moved:** a slope across the patch (a block not flat on the table, a wrong index in the material "
        "file): a slope error s moves a spot by about (n - 1) D s.\n\n";

    md += "## 2. The groove: the cone angle\n\n";
    md += fmt::format(
        "The groove was cut {:.2f} mm deep below the top as touched off. Measure its width W across the top at several "
        "places (a measuring microscope, or a loupe with a reticle). The cutter's included angle is\n\n"
        "    cone_angle_deg = 2 atan((W - {:.3f}) / (2 x {:.2f}))\n\n"
        "({:.3f} mm is the tip's flat.) The tool file's {:.1f} deg gives W = {:.3f} mm. Write what you measure into "
        "the "
        "tool file (`[tool] cone_angle_deg`). A touch-off error d in depth changes W by 2 d tan(angle / 2).\n\n",
        depth, tip, depth, tip, deg(tool.cone_angle_rad), planner::grooveWidthMm(tool, depth));
    md += "| cone angle (deg) | 20 | 30 | 40 | 60 | 90 |\n| --- | --- | --- | --- | --- | --- |\n| W (mm) |";
    for (double a : {20.0, 30.0, 40.0, 60.0, 90.0}) {
        planner::Tool t = tool;
        t.cone_angle_rad = a * M_PI / 180.0;
        md += fmt::format(" {:.3f} |", planner::grooveWidthMm(t, depth));
    }

    md += "\n\n## 3. The ramp: the mechanical step\n\n";
    md += fmt::format(
        "The ramp is one straight command from {:.2f} to {:.2f} mm deep over {:.0f} mm: {:.0f} of RML-1's {:.3f} mm "
        "units. A machine whose Z moves in steps of s along a straight move cuts the floor as a staircase: about "
        "{:.2f} "
        "/ s risers, {:.0f} s / {:.2f} mm apart. Look along the floor in raking light with a loupe (or run a dial "
        "indicator along it) and count the risers N:\n\n"
        "    mechanical_step_z_mm = {:.2f} / N      (none you can find: finer than you can see)\n\n"
        "About {:.0f} risers {:.0f} mm apart mean the machine stands only on its programming unit: the fine pass's "
        "chords are then staircases and a lens scatters. Write what you find into the machine file (`[machine] "
        "mechanical_step_z_mm`, now {:.4f}). The coupon does not measure the step in X and Y "
        "(`mechanical_step_xy_mm`, now {:.4f}): a fraction of a micron along a line, too fine for it to show.\n\n",
        -ramp.from_mm.z_mm, -ramp.to_mm.z_mm, len, rise / unit, unit, rise, len, rise, rise, rise / unit,
        len * unit / rise, m.mechanical_step_z_mm, m.mechanical_step_xy_mm);
    md += "| mechanical step (mm) | 0.01 | 0.005 | 0.0025 | 0.001 |\n| --- | --- | --- | --- | --- |\n| risers |";
    for (double s : {0.01, 0.005, 0.0025, 0.001})
        md += fmt::format(" {:.0f} ({:.1f} mm apart) |", rise / s, len * s / rise);

    md +=
        "\n\n## 4. Then\n\n"
        "With the measured cone angle and mechanical step in the tool and machine files, `caustic run` plans, posts "
        "and predicts a lens with them (its as-milled face rounds the tip's height to the mechanical step; the "
        "compensation uses the cone). To see what the coupon itself should have come out as: `caustic dry-run "
        "coupon.rml -o milled.pfm --plan plan --design surface.pfm`, then `caustic simulate` on the as-milled "
        "surface it writes.\n";
    return md;
}

void writeCouponFiles(const fs::path& dir, const Coupon& k) {
    const CouponPrediction p = predictCoupon(k);
    fs::create_directories(dir);
    writePostedProgram(dir / "coupon.rml", k.rml);
    writePostedProgram(dir / "coupon.nc", k.gcode);
    writeSurface(dir / "surface.pfm", k.surface);
    writePlanDirectory(dir / "plan", k.plan, k.mill.machine, k.mill.tool, k.mill.stock, k.plan_options, "surface.pfm",
                       k.surface.pixel_mm);
    const double white = maxValue(p.designed.irradiance), dpmm = 1.0 / k.trace_options.wall.pixel_mm;
    writePngGrey8(dir / "wall-1to1.png", couponWallPicture(k, p.designed, white), dpmm);
    writePngGrey8(dir / "wall-as-milled-path.png", couponWallPicture(k, p.milled_path, white), dpmm);
    writePngGrey8(dir / "wall-as-milled-unit.png", couponWallPicture(k, p.milled_unit, white), dpmm);
    writeFileAtomically(dir / "coupon.json", couponJson(k, p).dump(2) + "\n");
    writeFileAtomically(dir / "coupon.md", couponPage(k, p));
    spdlog::info("coupon: {} patches, a groove and a ramp; about {}", k.spots.size(), hms(k.rml.estimate.time_s));
}

}  // namespace caustic::pipeline
