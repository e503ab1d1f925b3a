#pragma once
// The test coupon (`caustic coupon`, docs/machining.md "The test coupon"): a
// small job to cut on the real mill before a lens, to settle what the
// simulation assumes about the mill and the cutter. On the job's machine, tool
// and stock, at the job's patch size and distance:
//   - three micropatches in a row, each throwing one known Gaussian (round,
//     tall, tilted) onto the wall, cut by the usual draft and fine passes;
//   - a groove at a constant depth: its width gives the cone's included angle;
//   - a ramp, one straight move down a few programming units over 20 mm: the
//     treads on its floor give the machine's mechanical step in Z.
// Written into a directory: coupon.rml and coupon.nc (+ sidecars), surface.pfm
// (+ .json), plan/ (the patches' plan, for `caustic dry-run --plan`),
// wall-1to1.png (the expected wall picture, scale in its pHYs: print at 100 %),
// wall-as-milled-path.png and wall-as-milled-unit.png (what the cut face should
// throw with a continuous Z, or a Z that stands only on the programming unit),
// coupon.json (the figures) and coupon.md (how to cut it and read it back into
// the tool and machine files).

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "caustic/core/decomposition/gaussian_mixture.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/image.h"
#include "caustic/pipeline/config/job_config.h"
#include "caustic/pipeline/config/machine_config.h"
#include "caustic/pipeline/mill.h"
#include "caustic/planner/estimate.h"
#include "caustic/planner/plan.h"
#include "caustic/planner/test_cuts.h"

namespace caustic::pipeline {

struct CouponOptions {
    std::int64_t photons = 4'000'000;  // for the expected wall picture
    double groove_depth_mm = 0.5;      // below the top as touched off
    double ramp_rise_mm = 0.05;        // the ramp's fall over its 20 mm (0.20 to 0.25 mm deep by default)
};

// One patch of the coupon and the spot it throws.
struct CouponSpot {
    std::string name;
    Eigen::Vector2d patch_centre_mm;  // on the lens, optics frame
    Gaussian kernel;                  // on the wall, optics frame
};

struct Coupon {
    CouponOptions options;
    MillSetup mill;   // machine, tool (a cone), stock
    Surface surface;  // the three patches side by side, optics frame
    std::vector<CouponSpot> spots;
    double truncation_sigmas = 3.0;  // each spot's kernel is cut here (the job's)
    planner::PlanOptions plan_options;
    planner::Plan plan;                  // draft and fine over the patches
    std::vector<planner::TestCut> cuts;  // the groove, then the ramp (machine frame)
    planner::Toolpath toolpath;          // the plan's passes, then the test cuts
    planner::TimeEstimate estimate;      // of the whole toolpath
    PostedProgram rml, gcode;
    TraceOptions trace_options;  // the expected picture's wall window (0.1 mm pixels)
};

// The smallest block the coupon fits (mm): the patches, the groove and the ramp.
constexpr double kCouponStockXMm = 30.0, kCouponStockYMm = 16.0;

// Everything computed, nothing traced or written. Throws InputError for a tool
// that is not a cone, a stock smaller than kCouponStock or too thin for the
// patches' relief, or anything the planner or the post refuses.
Coupon designCoupon(const DesignJob& job, const MillSetup& mill, const CouponOptions& options = {});

// The expected wall picture to print: dark where the light lands on white, ticks
// pointing at each spot's centre from outside its support, a cross on the
// coupon's axis and a 10 mm bar in the lower-left corner; as seen facing the
// wall. `white`: the irradiance drawn black (0: the trace's brightest).
Image couponWallPicture(const Coupon& coupon, const TraceResult& trace, double white = 0.0);

// The face the posted RML-1 program cuts over the patches, in the optics frame:
// its straight moves as read back, swept exactly (planner/swept_face.h: the cone
// cutter, straight moves between commanded points, the tip's height in steps of
// `mechanical_step_z_mm`, 0: continuous) on the machine's lattice at `pixel_mm`.
Surface couponMilledSurface(const Coupon& coupon, double mechanical_step_z_mm, double pixel_mm = 0.01);

// Per spot: the share of its patch's light that lands inside the spot's
// designed support (its kernel's ellipse at truncation_sigmas): about 0.99 for
// the designed surface.
std::vector<double> spotLightKept(const Coupon& coupon, const TraceResult& trace);

// What the coupon should throw, traced: the designed surface, and the face the
// program cuts with a continuous Z (what the fine pass's path alone does) and
// with a Z that stands only on RML-1's unit (what the ramp would show as five
// risers). The machine file's finer step is not traced: at the patches' slopes
// its treads (16 um for 0.0025 mm at slope 0.16) are finer than the 0.01 mm
// face, and rays are the wrong model for steps of a few wavelengths.
struct CouponPrediction {
    TraceResult designed, milled_path, milled_unit;
    double unit_mm = 0.0;
    std::vector<double> kept_designed, kept_path, kept_unit;  // spotLightKept of each
};
CouponPrediction predictCoupon(const Coupon& coupon);

// coupon.json's figures and coupon.md's text.
nlohmann::json couponJson(const Coupon& coupon, const CouponPrediction& prediction);
std::string couponPage(const Coupon& coupon, const CouponPrediction& prediction);

// Traces what it should throw (predictCoupon) and writes the coupon's files into `dir` (created).
void writeCouponFiles(const std::filesystem::path& dir, const Coupon& coupon);

}  // namespace caustic::pipeline
