#include "cli/material_config.h"

#include <toml++/toml.h>

#include <cmath>

#include "caustic/core/error.h"

namespace caustic::cli {

Material readMaterial(const std::filesystem::path& path) {
    const std::string file = path.string();
    toml::table root;
    try {
        root = toml::parse_file(file);
    } catch (const toml::parse_error& e) {
        throw InputError(file + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
    }
    const toml::table* m = root["material"].as_table();
    if (!m) throw InputError(file + ": no [material] table");
    for (const auto& [key, value] : root)
        if (key.str() != "material") throw InputError(file + ": unknown table [" + std::string(key.str()) + "]");
    for (const auto& [key, value] : *m)
        if (key.str() != "name" && key.str() != "ior")
            throw InputError(file + ": unknown key material." + std::string(key.str()));
    Material out;
    const auto ior = (*m)["ior"];
    if (!ior.is_number()) throw InputError(file + ": material.ior must be a number");
    out.ior = ior.value<double>().value_or(0.0);
    if (!(out.ior > 1.0) || !std::isfinite(out.ior))
        throw InputError(file + ": material.ior must exceed 1, got " + std::to_string(out.ior));
    return out;
}

}  // namespace caustic::cli
