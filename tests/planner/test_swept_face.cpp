#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "caustic/core/util/error.h"
#include "caustic/planner/compensate.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/raster.h"
#include "caustic/planner/removal.h"
#include "caustic/planner/swept_face.h"

using namespace caustic;
using namespace caustic::planner;

namespace {
Tool coneTool(double angle_deg = 30.0) {
    Tool t;
    t.cone_angle_rad = angle_deg * M_PI / 180.0;
    return t;
}
double coneSlope(const Tool& t) { return 1.0 / std::tan(0.5 * t.cone_angle_rad); }

// The brute-force answer at one node for one move: the minimum over many
// points along it of Q(z) + phi(d).
double bruteForce(const TipSegment& m, const Tool& tool, double x, double y, double step, int n = 100000) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) / n;
        const double px = m.from_mm.x_mm + t * (m.to_mm.x_mm - m.from_mm.x_mm);
        const double py = m.from_mm.y_mm + t * (m.to_mm.y_mm - m.from_mm.y_mm);
        double z = m.from_mm.z_mm + t * (m.to_mm.z_mm - m.from_mm.z_mm);
        if (step > 0.0) z = step * std::round(z / step);
        best = std::min(best, z + profileHeight(tool, std::hypot(x - px, y - py)));
    }
    return best;
}

NodeGrid gridOver(double x0, double y0, double w, double h, double p) {
    NodeGrid g;
    g.pixel_mm = p;
    g.x0_mm = x0, g.y0_mm = y0;
    g.nx = static_cast<int>(std::lround(w / p)), g.ny = static_cast<int>(std::lround(h / p));
    return g;
}
}  // namespace

// One straight groove at depth D: across it, the cutter's own V, flat bottom of
// the tip's width and walls rising at the cone's slope, cut off by the top.
TEST(SweptFace, SingleGrooveIsTheConesV) {
    for (double angle : {30.0, 60.0}) {
        const Tool tool = coneTool(angle);
        const double D = 0.2, c = coneSlope(tool), rt = 0.5 * tool.tip_diameter_mm;
        const NodeGrid g = gridOver(0.0, 0.0, 4.0, 3.0, 0.005);
        const std::vector<TipSegment> groove{{{0.5, 1.5, -D}, {3.5, 1.5, -D}}};
        const Heightmap f = sweptFace(groove, tool, g);
        const int i = g.nx / 2;
        for (int j = 0; j < g.ny; ++j) {
            const double dy = std::abs(g.yMm(j) - 1.5);
            const double expect = std::min(0.0, -D + (dy <= rt ? 0.0 : c * (dy - rt)));
            EXPECT_NEAR(f.at(i, j), expect, 1e-12) << angle << " deg, dy " << dy;
        }
        // The groove's width at the top says the cone angle: 2 (rt + D / c).
        int cut = 0;
        for (int j = 0; j < g.ny; ++j) cut += f.at(i, j) < -1e-9;
        EXPECT_NEAR(cut * g.pixel_mm, 2.0 * (rt + D / c), 2.0 * g.pixel_mm);
    }
}

// Two lines a stepover apart on a flat floor: the flat tip covers a stepover
// under its width; beyond, the cusp between them is c (s / 2 - rt).
TEST(SweptFace, CuspOfTwoLinesFromStepoverAndCone) {
    const Tool tool = coneTool();
    const double c = coneSlope(tool), rt = 0.5 * tool.tip_diameter_mm;
    for (double s : {0.02, 0.1, 0.3}) {
        const NodeGrid g = gridOver(1.49, -0.0005, 0.02, 2.0, 0.001);  // a strip across; a node row at y = 1
        const double ya = 1.0 - 0.5 * s, yb = 1.0 + 0.5 * s, z = -0.5;
        const std::vector<TipSegment> lines{{{0.2, ya, z}, {2.8, ya, z}}, {{2.8, yb, z}, {0.2, yb, z}}};
        const Heightmap f = sweptFace(lines, tool, g);
        double cusp = -1.0;
        const int i = g.nx / 2;
        for (int j = 0; j < g.ny; ++j)
            if (g.yMm(j) >= ya && g.yMm(j) <= yb) cusp = std::max(cusp, f.at(i, j) - z);
        EXPECT_NEAR(cusp, std::max(0.0, c * (0.5 * s - rt)), 1e-9) << "stepover " << s;
    }
}

// Lines on a plane z = m y sloped across them, each compensated onto the plane
// (lifted by m rt: the flat tip's uphill edge touches it). The flat tips overlap
// (s < 2 rt), so the face is a staircase: the lowest line whose tip covers y,
// until the cone of the line below rises to it. Closed form of the cusp above
// the plane: m s (1 - m / c); the cutter's predictedCuspMm agrees.
TEST(SweptFace, CuspOnASlopeClosedForm) {
    const Tool tool = coneTool();
    const double c = coneSlope(tool), rt = 0.5 * tool.tip_diameter_mm, s = 0.05;
    for (double m : {0.2, 0.8}) {
        std::vector<TipSegment> lines;
        for (int j = -6; j <= 6; ++j) {
            const double y = 1.0 + j * s, z = -1.0 + m * (y - 1.0) + m * rt;
            lines.push_back({{0.2, y, z}, {1.8, y, z}});
        }
        const NodeGrid g = gridOver(1.0, 1.0, 0.00002, s, 0.00001);
        const Heightmap f = sweptFace(lines, tool, g);
        double cusp = -1.0;
        for (int j = 0; j < g.ny; ++j) cusp = std::max(cusp, f.at(0, j) - (-1.0 + m * (g.yMm(j) - 1.0)));
        EXPECT_NEAR(cusp, m * s * (1.0 - m / c), 5e-5) << "slope " << m;
        EXPECT_NEAR(cusp, predictedCuspMm(tool, s, m, 20001), 2e-4) << "slope " << m;
    }
}

// A line rising along its length at slope g: on the line the flat tip's lower
// edge cuts, z0 + g (x - rt); at a distance e >= rt beside it, the cone's contact
// point slides downhill: z0 + g x + e sqrt(c^2 - g^2) - c rt.
TEST(SweptFace, SlopedLineClosedForm) {
    const Tool tool = coneTool();
    const double c = coneSlope(tool), rt = 0.5 * tool.tip_diameter_mm;
    for (double gslope : {0.1, 0.5, -1.5}) {
        const double z0 = -2.0;
        const std::vector<TipSegment> line{{{0.0, 1.0, z0}, {4.0, 1.0, z0 + 4.0 * gslope}}};
        const NodeGrid g = gridOver(0.0, 0.0, 4.0, 2.0, 0.005);
        const Heightmap f = sweptFace(line, tool, g, {.top_z_mm = 10.0});
        const double ag = std::abs(gslope);
        for (int i = g.nx / 4; i < 3 * g.nx / 4; i += 7) {
            const double x = g.xMm(i);
            // On the line (the row at y = 1 is not a node row: take e = 0.0025).
            for (int j : {199, 200, 230, 260}) {
                const double e = std::abs(g.yMm(j) - 1.0);
                const double zx = z0 + gslope * x;
                double expect;
                if (e >= rt) {
                    expect = zx + e * std::sqrt(c * c - gslope * gslope) - c * rt;
                } else {
                    const double w = std::sqrt(rt * rt - e * e), v = std::max(w, e * ag / std::sqrt(c * c - ag * ag));
                    expect = zx - ag * v + c * std::max(0.0, std::hypot(e, v) - rt);
                }
                EXPECT_NEAR(f.at(i, j), expect, 1e-9) << "slope " << gslope << " x " << x << " e " << e;
            }
        }
    }
}

// The closed form against the brute-force minimum along random moves, with and
// without a mechanical step (the step's staircase included).
TEST(SweptFace, MatchesBruteForceOnRandomMoves) {
    const Tool tool = coneTool();
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (double step : {0.0, 0.001, 0.01}) {
        for (int trial = 0; trial < 8; ++trial) {
            TipSegment m{{0.5 + u(rng), 0.5 + u(rng), -1.0 + 0.5 * u(rng)},
                         {0.5 + u(rng), 0.5 + u(rng), -1.0 + 0.5 * u(rng)}};
            if (trial == 0) m.to_mm.x_mm = m.from_mm.x_mm, m.to_mm.y_mm = m.from_mm.y_mm;  // a plunge
            if (trial == 1)
                m.to_mm.z_mm =
                    m.from_mm.z_mm + 5.0 * std::hypot(m.to_mm.x_mm - m.from_mm.x_mm,
                                                      m.to_mm.y_mm - m.from_mm.y_mm);  // steeper than the cone
            const NodeGrid g = gridOver(0.0, 0.0, 2.0, 2.0, 0.05);
            SweptFaceOptions o;
            o.mechanical_step_mm = step;
            o.tile_px = 16;
            const Heightmap f = sweptFace({m}, tool, g, o);
            const double len = std::hypot(m.to_mm.x_mm - m.from_mm.x_mm, m.to_mm.y_mm - m.from_mm.y_mm);
            const double slack = (std::abs(m.to_mm.z_mm - m.from_mm.z_mm) + 4.0 * len) / 100000.0 + 1e-12;
            for (int j = 0; j < g.ny; j += 6)
                for (int i = 0; i < g.nx; i += 6) {
                    const double bf = std::min(0.0, bruteForce(m, tool, g.xMm(i), g.yMm(j), step));
                    EXPECT_LE(f.at(i, j), bf + 1e-12) << "step " << step << " trial " << trial;
                    EXPECT_GE(f.at(i, j), bf - slack) << "step " << step << " trial " << trial;
                }
        }
    }
}

// Moves along grid rows at constant heights, and plunges onto nodes: the
// removal simulation is exact there, and the two agree bit for bit. On a planned
// lens's passes (rows, rising and falling) the removal samples the moves at the
// nodes only: the exact face is never above it and at most the steepest slope
// along a line times a pixel below.
TEST(SweptFace, AgreesWithTheRemovalSimulation) {
    const Tool tool = coneTool();
    const double p = 0.01;
    Heightmap stock(240, 200, p, 0.0, 0.0, 0.0);
    const NodeGrid g{stock.nx, stock.ny, p, 0.0, 0.0};
    ToolpathPass pass;
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> row(20, 180), col(20, 220);
    std::uniform_real_distribution<double> depth(0.01, 0.6);
    for (int k = 0; k < 25; ++k) {
        const int j = row(rng), ia = col(rng), ib = col(rng);
        const double z = -depth(rng);
        pass.moves.push_back({MoveKind::Rapid, {stock.xMm(ia), stock.yMm(j), 1.0}});
        pass.moves.push_back({MoveKind::Plunge, {stock.xMm(ia), stock.yMm(j), z}});
        pass.moves.push_back({MoveKind::Cut, {stock.xMm(ib), stock.yMm(j), z}});
        pass.moves.push_back({MoveKind::Rapid, {stock.xMm(ib), stock.yMm(j), 1.0}});
    }
    const Point3 park{stock.xMm(0), stock.yMm(0), 1.0};
    const Heightmap removed = removeMaterial(stock, pass, park, tool);
    Toolpath path;
    path.park_mm = park;
    path.passes.push_back(pass);
    const Heightmap exact = sweptFace(toolpathSegments(path), tool, g);
    for (std::size_t n = 0; n < exact.z_mm.size(); ++n) ASSERT_NEAR(exact.z_mm[n], removed.z_mm[n], 1e-12) << n;

    // A planned bumpy part: fine and draft rasters over a compensated heightmap.
    Surface s = makeSlab(150, 150, 0.02, 3.0);
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) {
            const Eigen::Vector2d q = s.sampleMm(i, j);
            s.at(i, j) = static_cast<float>(3.0 + 0.4 * std::sin(2.1 * q.x()) * std::cos(1.7 * q.y()));
        }
    Stock block;
    block.size_x_mm = block.size_y_mm = 5.0;
    block.thickness_mm = 5.0;
    const PartPlacement place = placePart(s, block);
    const Heightmap part = machineHeightmap(s, place, 5, &block);
    const Heightmap comp = compensate(part, makeFootprint(tool, part.pixel_mm));
    RasterOptions ro;
    ro.tolerance_mm = 0.0;
    Toolpath planned;
    planned.park_mm = {0.0, 0.0, 5.0};
    planned.passes.push_back(planDraftPass(comp, tool, Machine{}, ro));
    planned.passes.push_back(planFinePass(comp, tool, Machine{}, ro));
    const Heightmap top(part.nx, part.ny, part.pixel_mm, part.x0_mm, part.y0_mm, 0.0);
    const Heightmap r = removeMaterial(top, planned, tool);
    const Heightmap e =
        sweptFace(toolpathSegments(planned), tool, {part.nx, part.ny, part.pixel_mm, part.x0_mm, part.y0_mm});
    double steepest = 0.0;
    for (const ToolpathPass& ps : planned.passes)
        for (std::size_t k = 1; k < ps.moves.size(); ++k) {
            const Point3 &a = ps.moves[k - 1].to, &b = ps.moves[k].to;
            const double len = std::hypot(b.x_mm - a.x_mm, b.y_mm - a.y_mm);
            if (len > 0.0 && ps.moves[k].kind == MoveKind::Cut)
                steepest = std::max(steepest, std::abs(b.z_mm - a.z_mm) / len);
        }
    double below = 0.0;
    for (std::size_t n = 0; n < e.z_mm.size(); ++n) {
        EXPECT_LE(e.z_mm[n], r.z_mm[n] + 1e-12) << n;
        below = std::max(below, r.z_mm[n] - e.z_mm[n]);
    }
    EXPECT_LE(below, steepest * part.pixel_mm + 1e-9);
    EXPECT_GT(steepest, 0.3);
}

// The face is computed tile by tile: the tile count, each tile's size and the
// working memory follow from tile_px, and the tiling does not change a value.
TEST(SweptFace, TilesBoundTheMemoryAndLeaveValuesAlone) {
    const Tool tool = coneTool();
    std::vector<TipSegment> moves;
    for (int j = 0; j < 40; ++j) {
        const double y = 0.1 + 0.05 * j;
        moves.push_back({{0.1, y, -0.3 - 0.01 * j}, {2.9, y, -0.2 + 0.1 * std::sin(j)}});
    }
    const NodeGrid g = gridOver(0.0, 0.0, 3.0, 2.0, 0.01);  // 300 x 200 nodes
    SweptFaceOptions o;
    o.tile_px = 64;
    long calls = 0, nodes = 0;
    int largest = 0;
    const SweptFaceStats st = sweepFace(moves, tool, g, o, [&](int, int, int w, int h, const double*) {
#pragma omp critical
        {
            ++calls;
            nodes += static_cast<long>(w) * h;
            largest = std::max(largest, w * h);
        }
    });
    EXPECT_EQ(st.tiles, 5 * 4);
    EXPECT_EQ(calls, 20);
    EXPECT_EQ(nodes, 300L * 200L);
    EXPECT_LE(largest, 64 * 64);
    EXPECT_EQ(st.tile_bytes, 64u * 64u * sizeof(double));
    EXPECT_EQ(st.segments, moves.size());
    o.tile_px = 512;
    SweptFaceStats one;
    const Heightmap whole = sweptFace(moves, tool, g, o, &one);
    EXPECT_EQ(one.tiles, 1);
    o.tile_px = 64;
    const Heightmap tiled = sweptFace(moves, tool, g, o);
    for (std::size_t n = 0; n < whole.z_mm.size(); ++n) ASSERT_EQ(whole.z_mm[n], tiled.z_mm[n]) << n;
}

// The mechanical step: a move rising 0.1 mm per mm cut with 0.01 mm steps (the
// programming unit: the pessimistic machine) leaves a staircase within half a
// step of the straight move's face; with no step the face is the straight one.
TEST(SweptFace, MechanicalStepLeavesAStaircase) {
    const Tool tool = coneTool();
    const std::vector<TipSegment> line{{{0.0, 0.5, -1.0}, {3.0, 0.5, -0.7}}};
    const NodeGrid g = gridOver(0.0, 0.0, 3.0, 1.0, 0.001);
    SweptFaceOptions smooth, stepped;
    stepped.mechanical_step_mm = 0.01;
    const Heightmap a = sweptFace(line, tool, g, smooth), b = sweptFace(line, tool, g, stepped);
    const int j = 499;  // 0.0005 mm beside the line
    double most = 0.0;
    std::set<long> treads;  // the levels the stepped face rests on: whole steps
    for (int i = 500; i < 2500; ++i) {
        most = std::max(most, std::abs(b.at(i, j) - a.at(i, j)));
        EXPECT_LE(std::abs(b.at(i, j) - a.at(i, j)), 0.005 + 1e-12);
        const double steps = b.at(i, j) / 0.01;
        if (std::abs(steps - std::round(steps)) < 1e-9) treads.insert(std::lround(steps));
    }
    EXPECT_GT(most, 0.004);                                      // the steps show
    EXPECT_NEAR(static_cast<double>(treads.size()), 21.0, 1.0);  // 2 mm at 0.1 mm/mm: twenty 0.01 mm risers
}

TEST(SweptFace, RefusesWhatItCannotModel) {
    Tool ball = coneTool();
    ball.shape = CutterShape::BallEnd;
    ball.flute_length_mm = 3.0;
    const NodeGrid g = gridOver(0.0, 0.0, 1.0, 1.0, 0.01);
    EXPECT_THROW(sweptFace({}, ball, g), InputError);
    EXPECT_THROW(sweptFace({}, coneTool(), NodeGrid{}), InputError);
    EXPECT_THROW(sweptFace({}, coneTool(), g, {.tile_px = 4}), InputError);
    EXPECT_THROW(sweptFace({}, coneTool(), g, {.mechanical_step_mm = -0.001}), InputError);
    const Heightmap untouched = sweptFace({}, coneTool(), g, {.top_z_mm = 0.25});
    for (double z : untouched.z_mm) EXPECT_EQ(z, 0.25);
}

// The face's nodes sit on the machine's lattice over the part's footprint, edges
// included, and the optics-frame shell's samples are those nodes, rows mirrored.
TEST(SweptFace, LatticeGridAndOpticsShell) {
    const Surface design = makeSlab(140, 100, 0.02, 4.0, Eigen::Vector2d(-1.4, -1.0));
    Stock block;
    block.size_x_mm = block.size_y_mm = 20.0;
    block.thickness_mm = 8.0;
    const PartPlacement pl = placePart(design, block, Eigen::Vector2d(5.0, 7.0));
    const NodeGrid g = latticeFaceGrid(pl, 0.01);
    EXPECT_EQ(g.nx, 281);
    EXPECT_EQ(g.ny, 201);
    EXPECT_NEAR(g.xMm(0), 5.0, 1e-12);
    EXPECT_NEAR(g.yMm(g.ny - 1), 9.0, 1e-12);
    Surface shell = opticsFaceShell(g, pl, design);
    EXPECT_EQ(shell.ior, design.ior);
    EXPECT_EQ(shell.distance_mm, design.distance_mm);
    for (int j : {0, 57, g.ny - 1})
        for (int i : {0, 99, g.nx - 1}) {
            const Eigen::Vector2d o = shell.sampleMm(i, g.ny - 1 - j);
            const Point3 m = machineFromOptics(pl, {o.x(), o.y(), -1.0});
            EXPECT_NEAR(m.x_mm, g.xMm(i), 1e-9);
            EXPECT_NEAR(m.y_mm, g.yMm(j), 1e-9);
        }
    std::vector<double> z(4, pl.floor_z_mm + 3.5);
    z[3] = pl.floor_z_mm + 2.0;
    setFaceTile(shell, pl, 10, 20, 2, 2, z.data());
    EXPECT_FLOAT_EQ(shell.at(10, g.ny - 1 - 20), 3.5f);
    EXPECT_FLOAT_EQ(shell.at(11, g.ny - 1 - 21), 2.0f);
    EXPECT_THROW(latticeFaceGrid(pl, 0.0), InputError);

    // A window of the optics frame: the lattice nodes inside it, edges included; its
    // shell's footprint covers it when grown by a pitch each way (as run's wave check does).
    const Eigen::Vector2d w0(-0.5037, 0.2011), size(0.4, 0.3);
    const NodeGrid gw = latticeFaceGrid(pl, 0.001, w0, size);
    EXPECT_EQ(gw.nx, 400);  // 0.4 mm from an odd micron: 400 nodes, not 401
    const Point3 corner = machineFromOptics(pl, {w0.x(), w0.y() + size.y(), 0.0});
    EXPECT_GE(gw.xMm(0), corner.x_mm - 1e-12);
    EXPECT_LT(gw.xMm(0), corner.x_mm + 0.001);
    EXPECT_NEAR(std::remainder(gw.xMm(0), 0.001), 0.0, 1e-12);
    const Surface ws = opticsFaceShell(
        latticeFaceGrid(pl, 0.001, w0 - Eigen::Vector2d::Constant(0.001), size + Eigen::Vector2d::Constant(0.002)), pl,
        design);
    EXPECT_LE(ws.origin_mm.x(), w0.x());
    EXPECT_LE(ws.origin_mm.y(), w0.y());
    EXPECT_GE(ws.origin_mm.x() + ws.widthMm(), w0.x() + size.x());
    EXPECT_GE(ws.origin_mm.y() + ws.heightMm(), w0.y() + size.y());
    // The whole footprint as a window is the footprint's grid.
    const NodeGrid whole = latticeFaceGrid(pl, 0.01, pl.optics_origin_mm, Eigen::Vector2d(pl.width_mm, pl.height_mm));
    EXPECT_EQ(whole.nx, g.nx);
    EXPECT_EQ(whole.ny, g.ny);
    EXPECT_NEAR(whole.x0_mm, g.x0_mm, 1e-12);
    EXPECT_NEAR(whole.y0_mm, g.y0_mm, 1e-12);
}
