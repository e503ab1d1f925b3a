#include "caustic/pipeline/config/material_config.h"

#include <string>

#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/toml_reader.h"

namespace caustic::pipeline {

Material readMaterial(const std::filesystem::path& path) {
    const std::string file = path.string();
    const toml::table root = parseTomlFile(path);
    checkTables(root, file, {"material"});
    const toml::table* m = root["material"].as_table();
    if (!m) throw InputError(file + ": no [material] table");
    TableReader r(m, file, "material");
    std::string name;  // for people; read to check its type
    r.read("name", name);
    Material out;
    out.ior = 0.0;
    if (!r.read("ior", out.ior)) throw InputError(file + ": material.ior is missing");
    r.rejectUnknown();
    if (!(out.ior > 1.0)) throw InputError(file + ": material.ior must exceed 1, got " + std::to_string(out.ior));
    return out;
}

}  // namespace caustic::pipeline
