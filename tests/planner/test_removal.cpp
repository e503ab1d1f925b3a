#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "caustic/core/util/error.h"
#include "caustic/planner/compensate.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/raster.h"
#include "caustic/planner/removal.h"

using namespace caustic;
using namespace caustic::planner;

namespace {
// A lens-like surface in the optics frame: smooth bumps on a slab, T in about [2.5, 6.5] mm.
Surface bumpySurface(int n, double pixel, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Surface s = makeSlab(n, n, pixel, 4.5);
    struct Bump {
        double x, y, a, w;
    };
    std::vector<Bump> bumps;
    for (int k = 0; k < 8; ++k)
        bumps.push_back({u(rng) * n * pixel, u(rng) * n * pixel, (u(rng) - 0.5) * 2.0, 0.4 + 0.6 * u(rng)});
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d p = s.sampleMm(i, j);
            double t = 4.5;
            for (const Bump& b : bumps)
                t += b.a * std::exp(-((p.x() - b.x) * (p.x() - b.x) + (p.y() - b.y) * (p.y() - b.y)) / (b.w * b.w));
            s.at(i, j) = static_cast<float>(t);
        }
    return s;
}

struct Planned {
    Stock stock;
    PartPlacement placement;
    Heightmap part, comp;
    Toolpath path;
};

Planned plan(const Surface& s, const Tool& tool, char axis, double tolerance = 0.005) {
    Planned p;
    p.stock.size_x_mm = p.stock.size_y_mm = 20.0;
    p.stock.thickness_mm = 8.0;
    p.placement = placePart(s, p.stock);
    checkPlacement(s, p.placement, p.stock, Machine{}, "test surface");
    p.part = machineHeightmap(s, p.placement, 10, &p.stock);
    p.comp = compensate(p.part, makeFootprint(tool, s.pixel_mm));
    RasterOptions o;
    o.axis = axis;
    o.tolerance_mm = tolerance;
    p.path.park_mm = {0, 0, Machine{}.safe_z_mm};
    p.path.passes.push_back(planDraftPass(p.comp, tool, Machine{}, o));
    p.path.passes.push_back(planFinePass(p.comp, tool, Machine{}, o));
    return p;
}

Heightmap stockOver(const Heightmap& grid) {
    return Heightmap(grid.nx, grid.ny, grid.pixel_mm, grid.x0_mm, grid.y0_mm, 0.0);
}

ToolpathPass layerOf(const ToolpathPass& pass, std::size_t l) {
    ToolpathPass out = pass;
    const std::size_t end = l + 1 < pass.layer_first_move.size() ? pass.layer_first_move[l + 1] : pass.moves.size();
    out.moves.assign(pass.moves.begin() + static_cast<std::ptrdiff_t>(pass.layer_first_move[l]),
                     pass.moves.begin() + static_cast<std::ptrdiff_t>(end));
    return out;
}
}  // namespace

TEST(Removal, DraftLeavesItsStockAndFineNeverGouges) {
    const Tool tool;  // C2-171-010K, 30 degrees
    for (const char axis : {'x', 'y'}) {
        const Surface s = bumpySurface(140, 0.02, axis == 'x' ? 11 : 12);
        const Planned p = plan(s, tool, axis);
        const ToolpathPass& draft = p.path.passes[0];
        const ToolpathPass& fine = p.path.passes[1];
        const Heightmap after_draft = removeMaterial(stockOver(p.part), draft, p.path.park_mm, tool);
        const Heightmap after_fine = removeMaterial(after_draft, fine, passEnd(draft, p.path.park_mm), tool);
        const double leave = tool.draft.leave_mm, tol = 0.005;
        double worst_gouge = -1e9;
        for (std::size_t k = 0; k < p.part.z_mm.size(); ++k) {
            // The draft never cuts into the 0.2 mm it leaves; the fine pass never cuts into the part.
            ASSERT_GE(after_draft.z_mm[k], p.part.z_mm[k] + leave - 1e-6) << k;
            worst_gouge = std::max(worst_gouge, p.part.z_mm[k] - after_fine.z_mm[k]);
        }
        EXPECT_LE(worst_gouge, 1e-6);
        // Where the cutter reaches the surface (the contact point of a tip
        // position on a line, found by brute force), the draft leaves 0.2 mm
        // and the fine pass leaves nothing but the simplification's tolerance.
        const Footprint f = makeFootprint(tool, p.part.pixel_mm);
        const std::vector<int> lines = rasterLines(p.part, axis, tool.draft.stepover_mm);
        int contacts = 0;
        for (std::size_t c = 0; c < lines.size(); c += 2)
            for (int k = 0; k < (axis == 'x' ? p.part.nx : p.part.ny); k += 5) {
                const int i = axis == 'x' ? k : lines[c], j = axis == 'x' ? lines[c] : k;
                double best = -1e9;
                int qi = -1, qj = -1;
                for (std::size_t o = 0; o < f.dx.size(); ++o) {
                    const int a = i + f.dx[o], b = j + f.dy[o];
                    if (a < 0 || b < 0 || a >= p.part.nx || b >= p.part.ny) continue;
                    const double v = p.part.at(a, b) - f.phi_mm[o];
                    if (v > best) best = v, qi = a, qj = b;
                }
                ASSERT_EQ(best, p.comp.at(i, j));
                const double S = p.part.at(qi, qj);
                EXPECT_LE(after_draft.at(qi, qj) - (S + leave), tol + 1e-6) << qi << "," << qj;
                EXPECT_LE(after_fine.at(qi, qj) - S, tol + 1e-6) << qi << "," << qj;
                ++contacts;
            }
        EXPECT_GT(contacts, 300);
    }
}

TEST(Removal, FineCuspsOnATiltedPlaneAreBoundedByThePrediction) {
    // The flat tip on a slope leaves terraces between lines: at most the predicted cusp.
    const Tool tool;
    for (const double slope : {0.0, 0.3, 1.0}) {
        Surface s = makeSlab(80, 80, 0.02, 3.0);
        for (int j = 0; j < s.ny; ++j)
            for (int i = 0; i < s.nx; ++i) s.at(i, j) = static_cast<float>(3.0 + slope * s.sampleMm(i, j).y());
        const Planned p = plan(s, tool, 'x', 0.0);
        const Heightmap f = removeMaterial(stockOver(p.part), p.path, tool);
        const double cusp = predictedCuspMm(tool, 0.02, slope);
        for (int j = 20; j < p.part.ny - 20; ++j)
            for (int i = 20; i < p.part.nx - 20; ++i) {
                const double left = f.at(i, j) - p.part.at(i, j);
                ASSERT_GE(left, -1e-6);
                ASSERT_LE(left, cusp + 1e-6) << "slope " << slope;
            }
    }
}

TEST(Removal, DraftCuspsOnATiltedPlaneAreThePredictedHeight) {
    Tool tool;
    tool.cone_angle_rad = 60.0 * M_PI / 180.0;
    const double slope = 0.3;  // across the x lines: T rises with optics y, so machine z falls with y
    Surface s = makeSlab(100, 100, 0.02, 3.0);
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) s.at(i, j) = static_cast<float>(3.0 + slope * s.sampleMm(i, j).y());
    const Planned p = plan(s, tool, 'x', 0.0);
    const Heightmap d = removeMaterial(stockOver(p.part), p.path.passes[0], p.path.park_mm, tool);
    const double cusp = predictedCuspMm(tool, 0.16, slope);
    EXPECT_GT(cusp, 0.01);
    double worst = 0.0;
    // Inside the part, away from its edges, where the moat changes the picture.
    for (int j = 20; j < p.part.ny - 20; ++j)
        for (int i = 20; i < p.part.nx - 20; ++i) {
            const double left = d.at(i, j) - (p.part.at(i, j) + tool.draft.leave_mm);
            ASSERT_GE(left, -1e-6);
            worst = std::max(worst, left);
        }
    EXPECT_LE(worst, cusp + 1e-6);
    EXPECT_GE(worst, 0.75 * cusp);  // and the bound is tight: the cusps are there
}

TEST(Removal, NoDraftLayerStepsDownMoreThanItsDepthAndAllStaysInTheEnvelope) {
    const Tool tool;
    const Surface s = bumpySurface(120, 0.02, 5);
    const Planned p = plan(s, tool, 'x');
    const ToolpathPass& draft = p.path.passes[0];
    ASSERT_GE(draft.layer_z_mm.size(), 2u);
    Heightmap material = stockOver(p.part);
    Point3 at = p.path.park_mm;
    for (std::size_t l = 0; l < draft.layer_z_mm.size(); ++l) {
        const ToolpathPass layer = layerOf(draft, l);
        const Heightmap tips = tipHeights(material, layer, at);
        for (std::size_t k = 0; k < tips.z_mm.size(); ++k)
            if (tips.z_mm[k] < draft.safe_z_mm) {
                ASSERT_LE(material.z_mm[k] - tips.z_mm[k], tool.draft.max_layer_mm + 1e-9) << "layer " << l;
            }
        material = removeMaterial(material, layer, at, tool);
        at = passEnd(layer, at);
    }
    EXPECT_NO_THROW(checkToolpathFits(p.path, p.stock, Machine{}));
    for (const ToolpathPass& pass : p.path.passes)
        for (const ToolpathMove& m : pass.moves) ASSERT_GE(m.to.z_mm, p.placement.floor_z_mm);
    // A path that dives under the floor, or leaves the table, is refused.
    Toolpath bad = p.path;
    bad.passes[1].moves.push_back({MoveKind::Cut, {1, 1, -8.5}});
    EXPECT_THROW(checkToolpathFits(bad, p.stock, Machine{}), InputError);
    bad = p.path;
    bad.passes[1].moves.push_back({MoveKind::Rapid, {-150, 1, 5}});
    EXPECT_THROW(checkToolpathFits(bad, p.stock, Machine{}), InputError);
}
