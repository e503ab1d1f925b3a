#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "caustic/core/io/image_io.h"
#include "caustic/core/io/mixture_io.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/simulation/metrics.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/job_config.h"
#include "cli/design_command.h"
#include "test_support.h"

using namespace caustic;
using caustic::test::TempDir;

namespace {

const std::string kSource = CAUSTIC_SOURCE_DIR;

std::filesystem::path writeJob(const TempDir& dir, const std::string& name, const std::string& text) {
    const auto path = dir / name;
    std::ofstream(path) << text;
    return path;
}

}  // namespace

TEST(DesignJob, PaperFileEqualsTheBuiltInDefaults) {
    pipeline::DesignJob job;
    pipeline::readJobFile(kSource + "/configs/jobs/paper.toml", job);
    const pipeline::DesignJob d;
    EXPECT_EQ(job.decompose.gaussians, d.decompose.gaussians);
    EXPECT_EQ(job.decompose.samples, d.decompose.samples);
    EXPECT_EQ(job.decompose.iterations, d.decompose.iterations);
    EXPECT_EQ(job.decompose.isotropic, d.decompose.isotropic);
    EXPECT_EQ(job.decompose.width_mm, d.decompose.width_mm);
    const AssemblyOptions& a = job.assembly;
    const AssemblyOptions& b = d.assembly;
    EXPECT_EQ(a.patch_mm, b.patch_mm);
    EXPECT_EQ(a.rows * a.cols, d.decompose.gaussians);  // the default grid is shaped from the aspect: 32 x 32
    EXPECT_EQ(a.pixel_mm, b.pixel_mm);
    EXPECT_EQ(a.base_thickness_mm, b.base_thickness_mm);
    EXPECT_EQ(a.optics.distance_mm, b.optics.distance_mm);
    EXPECT_EQ(a.optics.reflective, b.optics.reflective);
    EXPECT_EQ(a.optics.light.point, b.optics.light.point);
    EXPECT_EQ(a.mode, b.mode);
    EXPECT_EQ(a.assignment.exact_max, b.assignment.exact_max);
    EXPECT_EQ(a.height_rounds, b.height_rounds);
    EXPECT_EQ(a.truncation_sigmas, b.truncation_sigmas);
    EXPECT_EQ(a.patch_map, b.patch_map);
    EXPECT_EQ(a.patch_refinements, b.patch_refinements);
    EXPECT_EQ(a.moment_corrections, b.moment_corrections);
    EXPECT_EQ(a.correction_photons, b.correction_photons);
    EXPECT_EQ(a.anneal.sweeps, b.anneal.sweeps);
    EXPECT_EQ(a.anneal.initial_temperature, b.anneal.initial_temperature);
    EXPECT_EQ(a.anneal.final_temperature_ratio, b.anneal.final_temperature_ratio);
    EXPECT_EQ(a.anneal.swap_radius_cells, b.anneal.swap_radius_cells);
    EXPECT_EQ(a.anneal.compatibility_weight, b.anneal.compatibility_weight);
    EXPECT_EQ(a.anneal.smoothness_weight, b.anneal.smoothness_weight);
    EXPECT_EQ(job.simulate_photons, d.simulate_photons);
    EXPECT_EQ(job.simulate_normals, d.simulate_normals);
    EXPECT_EQ(job.mesh_grid_mm, d.mesh_grid_mm);
    EXPECT_EQ(job.mesh_format, d.mesh_format);
    EXPECT_EQ(job.source_deg, d.source_deg);
    // The material file gives PMMA's index, the built-in default.
    cli::DesignCommand c;
    c.job = kSource + "/configs/jobs/paper.toml";
    EXPECT_EQ(cli::designJob(c).assembly.optics.ior, b.optics.ior);
}

TEST(DesignCommand, SmallJobWritesEveryFileAndAnF) {
    TempDir dir;
    const auto out = dir / "lens";
    const auto r = test::runCaustic("design '" + kSource + "/examples/letter-f.png' -o '" + out.string() + "' --job '" +
                                        kSource + "/configs/jobs/small.toml' -q",
                                    dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;  // --quiet
    for (const char* f : {"mixture.json", "mixture-render.png", "mixture-ellipses.png", "surface.pfm", "surface.json",
                          "surface.png", "surface.stl", "caustic.png", "caustic.pfm", "metrics.json", "anneal.json"})
        EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
    const nlohmann::json m = nlohmann::json::parse(test::readBytes(out / "metrics.json"));
    EXPECT_GT(m["caustic_vs_mixture"]["ssim"].get<double>(), 0.5);
    EXPECT_GT(m["caustic_flux_inside_fraction"].get<double>(), 0.9);
    EXPECT_EQ(m["assembly"]["rows"].get<int>(), 8);
    const nlohmann::json a = nlohmann::json::parse(test::readBytes(out / "anneal.json"));
    EXPECT_EQ(a["energy"].size(), 201u);
    EXPECT_LE(a["energy"].back().get<double>(), a["energy"].front().get<double>());
    EXPECT_LT(m["mesh"]["deviation_mm"]["max"].get<double>(), 0.05);
    const Surface s = readSurface(out / "surface.pfm");
    EXPECT_EQ(s.nx, 1120);
    EXPECT_NEAR(s.pixel_mm, 0.02, 1e-12);
}

TEST(DesignCommand, BadJobsAreOneLineAndWriteNothing) {
    TempDir dir;
    const std::string small = test::readBytes(kSource + "/configs/jobs/small.toml");
    auto edit = [&](const std::string& from, const std::string& to) {
        std::string s = small;
        const auto at = s.find(from);
        EXPECT_NE(at, std::string::npos) << from;
        return s.replace(at, from.size(), to);
    };
    // Material paths are relative to the job file; these live elsewhere.
    auto absolute = [&](std::string s) {
        const std::string rel = "\"../materials/pmma.toml\"";
        return s.replace(s.find(rel), rel.size(), "\"" + kSource + "/configs/materials/pmma.toml\"");
    };
    const std::vector<std::pair<std::string, std::string>> cases = {
        {absolute(edit("cols = 8 ", "colums = 8 ")), "unknown key lens.colums"},
        {absolute(edit("patch_mm = 2.8", "patch_in = 0.11")), "unknown key lens.patch_in"},
        {absolute(edit("patch_mm = 2.8", "patch_mm = \"2.8 mm\"")), "lens.patch_mm must be a number"},
        {absolute(edit("rows = 8 ", "rows = 7 ")), "does not match decompose.gaussians"},
        {absolute(edit("patch_mm = 2.8", "patch_mm = 30.0")), "larger than the lens"},
        {absolute(edit("pixel_mm = 0.02", "pixel_mm = 0.02\ndistance_mm = 0.0")), "distance to the wall must be > 0"},
        {absolute(edit("[lens]", "[lenz]")), "unknown table [lenz]"},
        {absolute(edit("source_deg = 0.53", "source_deg = 45.0")), "light.source_deg must be between 0 and 30 degrees"},
        {edit("material = \"../materials/pmma.toml\"", "material = \"glass.toml\""), "glass.toml"},
    };
    for (std::size_t i = 0; i < cases.size(); ++i) {
        const auto job = writeJob(dir, "job" + std::to_string(i) + ".toml", cases[i].first);
        const auto out = dir / ("out" + std::to_string(i));
        const auto r = test::runCaustic(
            "design '" + kSource + "/examples/letter-f.png' -o '" + out.string() + "' --job '" + job.string() + "'",
            dir.path());
        EXPECT_EQ(r.exit_code, 2) << cases[i].second;
        EXPECT_EQ(test::countLines(r.err), 1) << r.err;
        EXPECT_NE(r.err.find(cases[i].second), std::string::npos) << r.err;
        EXPECT_FALSE(std::filesystem::exists(out)) << cases[i].second;
    }
    // An index of refraction <= 1 for a lens, through the material file.
    const auto glass = writeJob(dir, "air.toml", "[material]\nior = 1.0\n");
    const auto job = writeJob(dir, "air-job.toml", edit("\"../materials/pmma.toml\"", "\"air.toml\""));
    const auto r = test::runCaustic("design '" + kSource + "/examples/letter-f.png' -o '" + (dir / "air").string() +
                                        "' --job '" + job.string() + "'",
                                    dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("ior must exceed 1"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "air"));
}

// docs/architecture.md's frame test for what people see: letter-f.png reads as an F in
// caustic.png, for a lens and for a mirror (whose wall is seen facing +z, so its
// picture is laid mirrored and shown mirrored back; target.h).
TEST(DesignCommand, CausticPictureReadsAsTheFForALensAndForAMirror) {
    TempDir dir;
    const std::string small = test::readBytes(kSource + "/configs/jobs/small.toml");
    const Image f = loadLuminance(kSource + "/examples/letter-f.png");
    for (const bool reflective : {false, true}) {
        std::string text = small;
        text.replace(text.find("\"../materials/pmma.toml\""), std::string("\"../materials/pmma.toml\"").size(),
                     "\"" + kSource + "/configs/materials/pmma.toml\"");
        if (reflective) text.replace(text.find("[lens]\n"), 7, "[lens]\nreflective = true\n");
        const auto job = writeJob(dir, reflective ? "mirror.toml" : "lens.toml", text);
        const auto out = dir / (reflective ? "mirror" : "lens");
        const auto r = test::runCaustic(
            "design '" + kSource + "/examples/letter-f.png' -o '" + out.string() + "' --job '" + job.string() + "' -q",
            dir.path());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        // The mixture's picture is the F; the caustic (too coarse at 8 x 8 to
        // tell an F from its mirror by itself) is the mixture's picture.
        const char* what = reflective ? " (mirror)" : " (lens)";
        const Image mixture = loadLuminance(out / "mixture-render.png");
        const Image caustic = loadLuminance(out / "caustic.png");
        ASSERT_EQ(mixture.width, f.width);
        ASSERT_EQ(caustic.width, f.width);
        EXPECT_GT(compareToTarget(f, mixture).ssim, compareToTarget(test::mirroredImage(f, true), mixture).ssim + 0.1)
            << what;
        EXPECT_GT(compareToTarget(mixture, caustic).ssim,
                  compareToTarget(test::mirroredImage(mixture, true), caustic).ssim + 0.1)
            << what;
        // In the optics frame (seen from +z), traced here and not by the command:
        // a lens's wall holds the F, a mirror's the mirrored F, which its viewer,
        // looking along +z, sees as an F.
        const Surface lens = readSurface(out / "surface.pfm");
        TraceOptions t;
        t.photons = 2'000'000;
        t.wall = footprintWallGrid(lens, lens.widthMm() / f.width);
        ASSERT_EQ(t.wall.nx, f.width);
        const Image optics = tracePhotons(lens, t).irradiance;
        const double as_seen = compareToTarget(mixture, optics).ssim;
        const double mirrored = compareToTarget(test::mirroredImage(mixture, true), optics).ssim;
        if (reflective)
            EXPECT_GT(mirrored, as_seen + 0.1);
        else
            EXPECT_GT(as_seen, mirrored + 0.1);
        const GaussianMixture m = readMixture(out / "mixture.json");
        EXPECT_EQ(m.mirrored_for_mirror, reflective);
        EXPECT_EQ(lens.reflective, reflective);
    }
    // A lens's mixture cannot make a mirror: its picture faces the other way.
    const auto r = test::runCaustic("design '" + kSource + "/examples/letter-f.png' -o '" + (dir / "wrong").string() +
                                        "' --job '" + (dir / "mirror.toml").string() + "' --mixture '" +
                                        (dir / "lens" / "mixture.json").string() + "'",
                                    dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(test::countLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("made for a lens, not a mirror"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "wrong"));
}
