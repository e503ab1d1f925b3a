#pragma once
// Material files (TOML, configs/materials/).

#include <filesystem>

namespace caustic::pipeline {

struct Material {
    double ior = 1.49;  // PMMA near 589 nm: configs/materials/pmma.toml
};

// Reads [material] from a TOML file; throws InputError naming the file for a
// syntax error, an unknown key, or an index of refraction <= 1.
Material readMaterial(const std::filesystem::path& path);

}  // namespace caustic::pipeline
