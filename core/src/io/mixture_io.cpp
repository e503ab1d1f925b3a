#include "caustic/core/io/mixture_io.h"

#include <cmath>
#include <fstream>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/json_file.h"
#include "caustic/core/util/error.h"

namespace caustic {
namespace {

double finiteNumber(const nlohmann::json& j, const char* key, const std::string& where) {
    if (!j.contains(key)) throw InputError(where + ": missing \"" + key + "\"");
    const auto& v = j.at(key);
    if (!v.is_number()) throw InputError(where + ": \"" + key + "\" is not a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw InputError(where + ": \"" + key + "\" is not finite");
    return d;
}

double finiteElement(const nlohmann::json& v, const std::string& where) {
    if (!v.is_number()) throw InputError(where + " is not a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw InputError(where + " is not finite");
    return d;
}

}  // namespace

nlohmann::json mixtureToJson(const GaussianMixture& mixture) {
    nlohmann::json j;
    j["width_mm"] = mixture.width_mm;
    j["height_mm"] = mixture.height_mm;
    nlohmann::json list = nlohmann::json::array();
    for (const Gaussian& g : mixture.gaussians) {
        list.push_back({{"weight", g.weight},
                        {"mean_mm", {g.mean_mm.x(), g.mean_mm.y()}},
                        {"cov_mm2", {{g.cov_mm2(0, 0), g.cov_mm2(0, 1)}, {g.cov_mm2(1, 0), g.cov_mm2(1, 1)}}}});
    }
    j["gaussians"] = std::move(list);
    j["mirrored_for_mirror"] = mixture.mirrored_for_mirror;
    return j;
}

GaussianMixture mixtureFromJson(const nlohmann::json& j, const std::string& source) {
    if (!j.is_object()) throw InputError(source + ": not a JSON object");
    GaussianMixture m;
    m.width_mm = finiteNumber(j, "width_mm", source);
    m.height_mm = finiteNumber(j, "height_mm", source);
    if (!(m.width_mm > 0.0) || !(m.height_mm > 0.0))
        throw InputError(source + ": width_mm and height_mm must be positive");
    if (j.contains("mirrored_for_mirror")) {  // absent in older files: made for a lens
        if (!j.at("mirrored_for_mirror").is_boolean())
            throw InputError(source + ": mirrored_for_mirror must be true or false");
        m.mirrored_for_mirror = j.at("mirrored_for_mirror").get<bool>();
    }
    if (!j.contains("gaussians") || !j.at("gaussians").is_array() || j.at("gaussians").empty())
        throw InputError(source + ": \"gaussians\" must be a non-empty array");
    const auto& list = j.at("gaussians");
    for (std::size_t i = 0; i < list.size(); ++i) {
        const std::string where = source + ": gaussians[" + std::to_string(i) + "]";
        const auto& e = list[i];
        if (!e.is_object()) throw InputError(where + " is not an object");
        Gaussian g;
        g.weight = finiteNumber(e, "weight", where);
        if (!(g.weight > 0.0)) throw InputError(where + ": weight must be positive");
        if (!e.contains("mean_mm") || !e.at("mean_mm").is_array() || e.at("mean_mm").size() != 2)
            throw InputError(where + ": \"mean_mm\" must be [x, y]");
        for (int k = 0; k < 2; ++k) g.mean_mm[k] = finiteElement(e.at("mean_mm")[k], where + ".mean_mm");
        const auto& c = e.contains("cov_mm2") ? e.at("cov_mm2") : nlohmann::json();
        if (!c.is_array() || c.size() != 2 || !c[0].is_array() || !c[1].is_array() || c[0].size() != 2 ||
            c[1].size() != 2)
            throw InputError(where + ": \"cov_mm2\" must be [[a, b], [b, c]]");
        for (int r = 0; r < 2; ++r)
            for (int k = 0; k < 2; ++k) g.cov_mm2(r, k) = finiteElement(c[r][k], where + ".cov_mm2");
        checkCovariance(g.cov_mm2, where);
        m.gaussians.push_back(g);
    }
    return m;
}

nlohmann::json decompositionToJson(const Decomposition& d, const DecomposeOptions& o) {
    nlohmann::json j = mixtureToJson(d.mixture);
    nlohmann::json ll = nlohmann::json::array(), orphans = nlohmann::json::array();
    for (const EmIterationStats& s : d.em) {
        ll.push_back(s.log_likelihood);
        orphans.push_back(s.orphans);
    }
    j["log_likelihood"] = ll;
    j["log_likelihood_units"] =
        "mean ln(density in mm^-2) over covered samples, before each update; last entry: final kernels";
    j["orphan_samples"] = orphans;
    const EmIterationStats& last = d.em.back();
    j["orphan_fraction"] = static_cast<double>(last.orphans) / static_cast<double>(o.samples);
    j["starved_kernels"] = d.em.size() > 1 ? d.em[d.em.size() - 2].starved_kernels : 0;
    j["em_cost"] = {{"mean_candidates_per_sample", last.mean_candidates}, {"mean_active_per_sample", last.mean_active}};
    j["ccvt"] = {{"points", d.ccvt_points}, {"iterations", d.ccvt_iterations}, {"converged", d.ccvt_converged}};
    j["parameters"] = {{"gaussians", o.gaussians},
                       {"samples", o.samples},
                       {"iterations", o.iterations},
                       {"seed", o.seed},
                       {"isotropic", o.isotropic},
                       {"cutoff", o.cutoff},
                       {"eigenvalue_floor_px2", o.eigenvalue_floor_px2}};
    nlohmann::json per_iteration = nlohmann::json::array();
    for (const EmIterationStats& s : d.em) per_iteration.push_back(s.seconds);
    j["timing_s"] = {{"sampling", d.timings.sampling_s},    {"ccvt", d.timings.ccvt_s},
                     {"initial_kernels", d.timings.init_s}, {"em", d.timings.em_s},
                     {"em_per_pass", per_iteration},        {"total", d.timings.total_s}};
    return j;
}

GaussianMixture readMixture(const std::filesystem::path& path) {
    return mixtureFromJson(readJsonObjectFile(path, "a mixture"), path.string());
}

void writeJson(const std::filesystem::path& path, const nlohmann::json& json) {
    writeFileAtomically(path, json.dump(2) + "\n");
}

}  // namespace caustic
