#include "caustic/pipeline/config/job_config.h"

#include <cmath>
#include <set>
#include <string>

#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"
#include "caustic/pipeline/config/material_config.h"
#include "caustic/pipeline/config/toml_reader.h"

namespace caustic::pipeline {
namespace {

// [light] source_deg, or source_size_mm with source_distance_mm: one of the two.
void readLightSource(TableReader& r, const std::string& file, double& source_deg) {
    double deg = source_deg, size_mm = 0.0, distance_mm = 0.0;
    const bool by_angle = r.read("source_deg", deg);
    const bool by_size = r.read("source_size_mm", size_mm);
    const bool by_distance = r.read("source_distance_mm", distance_mm);
    if (by_angle && (by_size || by_distance))
        throw InputError(file + ": light.source_deg or light.source_size_mm + light.source_distance_mm, not both");
    if (by_size != by_distance)
        throw InputError(file + ": light.source_size_mm and light.source_distance_mm go together: give both");
    if (!by_size) {
        source_deg = deg;  // checked with the whole job
        return;
    }
    try {
        source_deg = sourceAngularDiameterDeg(size_mm, distance_mm);
    } catch (const InputError& e) {
        throw InputError(file + ": light: " + e.what());
    }
    if (source_deg > kMaxSourceDeg)
        throw InputError(file + ": light.source_size_mm = " + general(size_mm) +
                         " at source_distance_mm = " + general(distance_mm) + " is " + general(source_deg) +
                         " degrees across, more than " + general(kMaxSourceDeg));
}

}  // namespace

void validate(const DesignJob& job, const std::string& where) {
    auto fail = [&](const std::string& what) { throw InputError(where + ": " + what); };
    try {
        validate(job.decompose);
        validate(job.assembly);
    } catch (const InputError& e) {
        fail(e.what());
    }
    const AssemblyOptions& a = job.assembly;
    if (a.rows && static_cast<long long>(a.rows) * a.cols != job.decompose.gaussians)
        fail("lens.rows x lens.cols = " + std::to_string(a.rows) + " x " + std::to_string(a.cols) +
             " does not match decompose.gaussians = " + std::to_string(job.decompose.gaussians));
    if (job.lens_width_mm < 0.0 || !std::isfinite(job.lens_width_mm)) fail("lens.width_mm must be >= 0");
    if (job.lens_width_mm > 0.0) {
        if (a.patch_mm > job.lens_width_mm)
            fail("lens.patch_mm = " + std::to_string(a.patch_mm) +
                 " is larger than the lens (lens.width_mm = " + std::to_string(job.lens_width_mm) + ")");
        if (a.cols && std::abs(a.cols * a.patch_mm - job.lens_width_mm) > 1e-9 * job.lens_width_mm)
            fail("lens.width_mm = " + std::to_string(job.lens_width_mm) +
                 " is not lens.cols x lens.patch_mm = " + std::to_string(a.cols * a.patch_mm));
    }
    if (a.patch_mm > job.decompose.width_mm && job.lens_width_mm == 0.0)
        fail("lens.patch_mm = " + std::to_string(a.patch_mm) +
             " is larger than the lens (target.width_mm = " + std::to_string(job.decompose.width_mm) + ")");
    if (!(job.source_deg >= 0.0 && job.source_deg <= kMaxSourceDeg))
        fail("light.source_deg must be between 0 and " + general(kMaxSourceDeg) + " degrees, got " +
             general(job.source_deg));
    if (job.simulate_photons < 1) fail("simulate.photons must be >= 1");
    if (job.wave_patches < 0 || job.wave_patches > 64)
        fail("simulate.wave_patches must be 0 to 64, got " + std::to_string(job.wave_patches));
    if (job.wave_wavelengths_nm.empty() || job.wave_wavelengths_nm.size() > 16)
        fail("simulate.wave_wavelengths_nm must hold 1 to 16 wavelengths");
    for (double nm : job.wave_wavelengths_nm)
        if (!(nm >= 200.0 && nm <= 2000.0))
            fail("simulate.wave_wavelengths_nm must be 200 to 2000 nm each, got " + general(nm));
    // The machine's steps are 2.5 um on the EGX-600: a face finer than 0.2 um gains nothing.
    if (!(job.wave_face_pixel_mm >= 0.0002 && job.wave_face_pixel_mm <= 0.01))
        fail("simulate.wave_face_pixel_mm must be 0.0002 to 0.01 mm, got " + general(job.wave_face_pixel_mm));
    if (!(job.mesh_grid_mm > 0.0) || !std::isfinite(job.mesh_grid_mm)) fail("mesh.grid_mm must be > 0");
    if (job.mesh_format != "stl" && job.mesh_format != "obj" && job.mesh_format != "ply")
        fail("mesh.format must be stl, obj or ply, got \"" + job.mesh_format + "\"");
    const MillJob& m = job.mill;
    if (m.axis != "x" && m.axis != "y") fail("mill.axis must be \"x\" or \"y\", got \"" + m.axis + "\"");
    if (!(m.margin_mm >= 0.0) || !std::isfinite(m.margin_mm)) fail("mill.margin_mm must be >= 0");
    if (!(m.tolerance_mm >= 0.0) || !std::isfinite(m.tolerance_mm)) fail("mill.tolerance_mm must be >= 0");
    for (auto [key, v] : {std::pair{"mill.band_above_um", m.band_above_um}, {"mill.band_below_um", m.band_below_um}})
        if (!(v >= 0.0) || !(v <= 100.0)) fail(std::string(key) + " must be 0..100 um, got " + general(v));
    for (auto [key, v] :
         {std::pair{"mill.draft_stepover_mm", m.draft_stepover_mm}, {"mill.fine_stepover_mm", m.fine_stepover_mm}})
        if (v && (!(*v > 0.0) || !std::isfinite(*v)))
            fail(std::string(key) + " must be > 0, got " + std::to_string(*v));
    if (!(m.dry_run_pixel_mm > 0.0) || !std::isfinite(m.dry_run_pixel_mm))
        fail("dry_run.pixel_mm must be > 0, got " + std::to_string(m.dry_run_pixel_mm));
    // Finer than a micron nobody needs (and 1e9 nodes); coarser than 0.05 mm cannot hold a fine pass's line.
    if (!(m.face_pixel_mm >= 0.001 && m.face_pixel_mm <= 0.05))
        fail("dry_run.face_pixel_mm must be 0.001 to 0.05 mm, got " + general(m.face_pixel_mm));
    try {
        validateSurfaceSize(job.assembly, job.decompose.gaussians);  // after the lens's shape is known to be right
    } catch (const InputError& e) {
        fail(e.what());
    }
}

DesignJob loadDesignJob(const std::optional<std::filesystem::path>& file, const std::optional<std::string>& mode) {
    DesignJob job;
    if (file) readJobFile(*file, job);
    if (mode) job.assembly.mode = parseAssemblyMode(*mode);
    if (!job.material.empty()) job.assembly.optics.ior = readMaterial(job.material).ior;
    validate(job, file ? file->string() : std::string("the job"));
    return job;
}

void readJobFile(const std::filesystem::path& path, DesignJob& job) {
    const std::string file = path.string();
    const toml::table root = parseTomlFile(path);
    checkTables(
        root, file,
        {"job", "target", "decompose", "lens", "light", "assembly", "anneal", "simulate", "mesh", "mill", "dry_run"});
    DecomposeOptions& o = job.decompose;
    if (const toml::table* t = root["job"].as_table()) {
        TableReader r(t, file, "job");
        std::string description;  // for people; read to check its type
        r.read("description", description);
        r.rejectUnknown();
    }
    if (const toml::table* target = root["target"].as_table()) {
        TableReader r(target, file, "target");
        r.read("width_mm", o.width_mm);
        r.rejectUnknown();
    }
    if (const toml::table* d = root["decompose"].as_table()) {
        TableReader r(d, file, "decompose");
        r.read("gaussians", o.gaussians);
        r.read("samples", o.samples);
        r.read("iterations", o.iterations);
        r.read("seed", o.seed);
        r.read("isotropic", o.isotropic);
        r.read("cutoff", o.cutoff);
        r.read("eigenvalue_floor_px2", o.eigenvalue_floor_px2);
        r.read("ccvt_points_per_site", o.ccvt_points_per_site);
        r.read("ccvt_max_points", o.ccvt_max_points);
        r.read("ccvt_max_iterations", o.ccvt_max_iterations);
        r.read("ccvt_neighbours", o.ccvt_neighbours);
        r.rejectUnknown();
    }
    AssemblyOptions& a = job.assembly;
    if (const toml::table* t = root["lens"].as_table()) {
        TableReader r(t, file, "lens");
        r.read("patch_mm", a.patch_mm);
        r.read("rows", a.rows);
        r.read("cols", a.cols);
        r.read("width_mm", job.lens_width_mm);
        r.read("pixel_mm", a.pixel_mm);
        r.read("base_thickness_mm", a.base_thickness_mm);
        r.read("distance_mm", a.optics.distance_mm);
        r.read("reflective", a.optics.reflective);
        std::string material;
        r.read("material", material);
        if (!material.empty()) {
            std::filesystem::path m = material;
            job.material = m.is_absolute() ? m : path.parent_path() / m;
        }
        std::string mode = toString(a.mode);
        r.read("mode", mode);
        try {
            a.mode = parseAssemblyMode(mode);
        } catch (const InputError& e) {
            throw InputError(file + ": lens.mode: " + e.what());
        }
        r.rejectUnknown();
    }
    if (const toml::table* t = root["light"].as_table()) {
        TableReader r(t, file, "light");
        std::string kind = a.optics.light.point ? "point" : "collimated";
        r.read("kind", kind);
        if (kind != "point" && kind != "collimated")
            throw InputError(file + ": light.kind must be \"collimated\" or \"point\", got \"" + kind + "\"");
        a.optics.light.point = kind == "point";
        double x = a.optics.light.position_mm.x(), y = a.optics.light.position_mm.y(),
               z = a.optics.light.position_mm.z();
        r.read("x_mm", x);
        r.read("y_mm", y);
        r.read("z_mm", z);
        a.optics.light.position_mm = {x, y, z};
        readLightSource(r, file, job.source_deg);
        r.rejectUnknown();
    }
    if (const toml::table* t = root["assembly"].as_table()) {
        TableReader r(t, file, "assembly");
        r.read("exact_assignment_max", a.assignment.exact_max);
        r.read("height_rounds", a.height_rounds);
        r.read("truncation_sigmas", a.truncation_sigmas);
        std::string map = toString(a.patch_map);
        r.read("patch_map", map);
        try {
            a.patch_map = parsePatchMap(map);
        } catch (const InputError& e) {
            throw InputError(file + ": assembly.patch_map: " + e.what());
        }
        r.read("patch_refinements", a.patch_refinements);
        r.read("moment_corrections", a.moment_corrections);
        r.read("correction_photons", a.correction_photons);
        r.rejectUnknown();
    }
    if (const toml::table* t = root["anneal"].as_table()) {
        TableReader r(t, file, "anneal");
        r.read("sweeps", a.anneal.sweeps);
        r.read("initial_temperature", a.anneal.initial_temperature);
        r.read("final_temperature_ratio", a.anneal.final_temperature_ratio);
        r.read("swap_radius_cells", a.anneal.swap_radius_cells);
        r.read("compatibility_weight", a.anneal.compatibility_weight);
        r.read("smoothness_weight", a.anneal.smoothness_weight);
        r.read("seed", a.anneal.seed);
        r.rejectUnknown();
    }
    if (const toml::table* t = root["simulate"].as_table()) {
        TableReader r(t, file, "simulate");
        r.read("photons", job.simulate_photons);
        r.read("seed", job.simulate_seed);
        r.read("wave_patches", job.wave_patches);
        r.read("wave_wavelengths_nm", job.wave_wavelengths_nm);
        r.read("wave_face_pixel_mm", job.wave_face_pixel_mm);
        std::string normals = toString(job.simulate_normals);
        r.read("normals", normals);
        try {
            job.simulate_normals = parseSurfaceNormals(normals);
        } catch (const InputError& e) {
            throw InputError(file + ": simulate.normals: " + e.what());
        }
        r.rejectUnknown();
    }
    if (const toml::table* t = root["mesh"].as_table()) {
        TableReader r(t, file, "mesh");
        r.read("grid_mm", job.mesh_grid_mm);
        r.read("format", job.mesh_format);
        r.rejectUnknown();
    }
    auto relative = [&](const std::string& name) {
        const std::filesystem::path p = name;
        return p.is_absolute() ? p : path.parent_path() / p;
    };
    if (const toml::table* t = root["mill"].as_table()) {
        TableReader r(t, file, "mill");
        MillJob& m = job.mill;
        for (auto [key, target] : {std::pair{"machine", &m.machine},
                                   {"tool", &m.tool},
                                   {"stock", &m.stock},
                                   {"rough_tool", &m.rough_tool}}) {
            std::string name;
            r.read(key, name);
            if (!name.empty()) *target = relative(name);
        }
        r.read("axis", m.axis);
        r.read("one_way", m.one_way);
        r.read("tolerance_mm", m.tolerance_mm);
        r.read("lattice", m.lattice);
        r.read("band_above_um", m.band_above_um);
        r.read("band_below_um", m.band_below_um);
        r.read("margin_mm", m.margin_mm);
        for (auto [key, target] :
             {std::pair{"draft_stepover_mm", &m.draft_stepover_mm}, {"fine_stepover_mm", &m.fine_stepover_mm}}) {
            double v = 0.0;
            if (r.read(key, v)) *target = v;
        }
        r.rejectUnknown();
    }
    if (const toml::table* t = root["dry_run"].as_table()) {
        TableReader r(t, file, "dry_run");
        r.read("pixel_mm", job.mill.dry_run_pixel_mm);
        r.read("face_pixel_mm", job.mill.face_pixel_mm);
        r.rejectUnknown();
    }
    validate(job, file);
}

void applyJobFile(const std::filesystem::path& path, DecomposeOptions& o) {
    DesignJob job;
    job.decompose = o;
    readJobFile(path, job);
    o = job.decompose;
}

}  // namespace caustic::pipeline
