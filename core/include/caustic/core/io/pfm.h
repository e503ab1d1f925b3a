#pragma once
// Portable float maps: single-channel ("Pf") float32, rows stored bottom to top.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "caustic/core/util/image.h"

namespace caustic {

struct FloatMap {
    int width = 0;
    int height = 0;
    std::vector<float> values;  // row-major, row 0 at the BOTTOM, as the file stores it
};

// Little-endian "Pf" bytes (scale -1).
std::string encodePfm(const FloatMap& map);

// Parses "Pf" bytes of either endianness. `name` names the file in errors.
// Throws InputError for a bad header, a colour ("PF") map, more than
// `max_pixels` pixels (checked before allocating), or missing or trailing data.
FloatMap decodePfm(const std::string& bytes, const std::string& name, std::int64_t max_pixels = 400'000'000);

FloatMap readPfm(const std::filesystem::path& path, std::int64_t max_pixels = 400'000'000);
void writePfm(const std::filesystem::path& path, const FloatMap& map);

// An Image (row 0 at the top) as a float map and back: flips the rows.
FloatMap toFloatMap(const Image& image);
Image toImage(const FloatMap& map);

}  // namespace caustic
