// The whole optics chain on a small lens: picture -> mixture -> lens -> caustic.
#include <gtest/gtest.h>

#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/decomposition/mixture_render.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/lens/lens_assembly.h"
#include "caustic/core/simulation/metrics.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "test_support.h"

using namespace caustic;

namespace {

struct SmallLens {
    Target coarse;  // the wall, 64 x 64 pixels over the target
    Image render;   // the mixture on it
    Assembly assembly;
    TraceResult trace;
};

SmallLens designSmallLens(const std::string& image, AssemblyMode mode, bool reflective = false) {
    const Target target = makeTarget(loadLuminance(std::string(CAUSTIC_SOURCE_DIR) + "/" + image), 22.4);
    DecomposeOptions d;
    d.gaussians = 64;
    d.samples = 200'000;
    d.iterations = 30;
    d.width_mm = 22.4;
    const Decomposition dec = decompose(target, d);
    AssemblyOptions a;
    a.pixel_mm = 0.02;
    a.rows = a.cols = 8;
    a.mode = mode;
    a.optics.reflective = reflective;
    SmallLens out;
    out.assembly = assembleLens(dec.mixture, a);
    Image grid;
    grid.width = grid.height = 64;
    grid.pixels.assign(64 * 64, 1.0f);
    out.coarse = makeTarget(grid, 22.4);
    out.render = renderMixture(dec.mixture, out.coarse);
    TraceOptions t;
    t.photons = 1'000'000;
    t.wall = WallGrid{out.coarse.origin_mm, out.coarse.pixelMm(), 64, 64};
    out.trace = tracePhotons(out.assembly.surface, t);
    return out;
}

}  // namespace

// docs/architecture.md: the F of letter-f.png comes out an F on the simulated wall, not
// its mirror image (nor upside down).
TEST(LensDesign, TheLetterFComesOutAnF) {
    const SmallLens lens = designSmallLens("examples/letter-f.png", AssemblyMode::patches);
    const Surface& s = lens.assembly.surface;
    EXPECT_EQ(s.nx, 8 * 140);
    EXPECT_NEAR(*std::min_element(s.thickness_mm.begin(), s.thickness_mm.end()), 3.0, 1e-5);
    const double same = compareToTarget(lens.render, lens.trace.irradiance).ssim;
    const double mirrored = compareToTarget(test::mirroredImage(lens.render, true), lens.trace.irradiance).ssim;
    const double upside_down = compareToTarget(test::mirroredImage(lens.render, false), lens.trace.irradiance).ssim;
    std::printf("SSIM against the mixture %.3f, its mirror image %.3f, upside down %.3f\n", same, mirrored,
                upside_down);
    EXPECT_GT(same, 0.6);
    EXPECT_GT(same, mirrored + 0.2);
    EXPECT_GT(same, upside_down + 0.15);
    // Almost all the light lands on the picture.
    EXPECT_GT(lens.trace.accounting.on_image_power / lens.trace.accounting.traced_power, 0.95);
}

TEST(LensDesign, TheGlobalModeIsOneContinuousSurface) {
    const SmallLens patches = designSmallLens("examples/letter-f.png", AssemblyMode::patches);
    const SmallLens global = designSmallLens("examples/letter-f.png", AssemblyMode::global);
    // No steps: the steepest sample-to-sample slope is far below the patch mode's.
    EXPECT_LT(global.assembly.steepest_slope, 0.5 * patches.assembly.steepest_slope);
    EXPECT_GT(global.assembly.global_residual, 0.0);
    // It still throws an F.
    EXPECT_GT(compareToTarget(global.render, global.trace.irradiance).ssim,
              compareToTarget(test::mirroredImage(global.render, true), global.trace.irradiance).ssim + 0.1);
}

// The paper's Figure 14d: a first-surface mirror, the wall at z = +D.
TEST(LensDesign, AMirrorThrowsTheFToo) {
    const SmallLens lens = designSmallLens("examples/letter-f.png", AssemblyMode::patches, true);
    EXPECT_TRUE(lens.assembly.surface.reflective);
    const double same = compareToTarget(lens.render, lens.trace.irradiance).ssim;
    const double mirrored = compareToTarget(test::mirroredImage(lens.render, true), lens.trace.irradiance).ssim;
    std::printf("mirror: SSIM against the mixture %.3f, its mirror image %.3f\n", same, mirrored);
    EXPECT_GT(same, 0.6);
    EXPECT_GT(same, mirrored + 0.2);
    EXPECT_GT(lens.trace.accounting.on_image_power / lens.trace.accounting.traced_power, 0.95);
}
