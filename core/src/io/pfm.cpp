#include "caustic/core/io/pfm.h"

#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/user_files.h"
#include "caustic/core/util/error.h"

namespace caustic {

std::string encodePfm(const FloatMap& map) {
    std::string out = "Pf\n" + std::to_string(map.width) + " " + std::to_string(map.height) + "\n-1.0\n";
    const std::size_t header = out.size();
    out.resize(header + map.values.size() * 4);
    static_assert(std::endian::native == std::endian::little, "PFM writer assumes a little-endian host");
    std::memcpy(out.data() + header, map.values.data(), map.values.size() * 4);
    return out;
}

FloatMap decodePfm(const std::string& bytes, const std::string& name, std::int64_t max_pixels) {
    // Header: three whitespace-separated tokens after the magic, then one
    // whitespace character, then the raster.
    std::size_t pos = 0;
    auto token = [&]() -> std::string {
        while (pos < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
        const std::size_t start = pos;
        while (pos < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
        return bytes.substr(start, pos - start);
    };
    const std::string magic = token();
    if (magic == "PF") throw InputError(name + ": a colour PFM; expected a single-channel (Pf) map");
    if (magic != "Pf") throw InputError(name + ": not a PFM file (no Pf header)");
    const std::string w = token(), h = token(), s = token();
    if (pos >= bytes.size()) throw InputError(name + ": PFM header is incomplete");
    ++pos;  // the single whitespace character that ends the header
    long long width = 0, height = 0;
    double scale = 0.0;
    try {
        std::size_t used = 0;
        width = std::stoll(w, &used);
        if (used != w.size()) throw std::invalid_argument(w);
        height = std::stoll(h, &used);
        if (used != h.size()) throw std::invalid_argument(h);
        scale = std::stod(s, &used);
        if (used != s.size()) throw std::invalid_argument(s);
    } catch (const std::exception&) {
        throw InputError(name + ": PFM header has a bad size or scale: '" + w + " " + h + " " + s + "'");
    }
    if (width <= 0 || height <= 0) throw InputError(name + ": PFM has zero or negative size " + w + " x " + h);
    if (width > max_pixels || height > max_pixels || width * height > max_pixels)
        throw InputError(name + ": PFM is " + w + " x " + h + " pixels, more than the limit of " +
                         std::to_string(max_pixels));
    if (scale == 0.0 || !std::isfinite(scale)) throw InputError(name + ": PFM scale must be non-zero, got " + s);
    const auto count = static_cast<std::size_t>(width * height);
    if (bytes.size() - pos < count * 4)
        throw InputError(name + ": PFM data is truncated (" + std::to_string(bytes.size() - pos) + " bytes, expected " +
                         std::to_string(count * 4) + ")");
    if (bytes.size() - pos > count * 4)
        throw InputError(name + ": PFM has " + std::to_string(bytes.size() - pos - count * 4) + " bytes after its " +
                         w + " x " + h + " samples (not a single map, or a wrong header)");
    FloatMap map;
    map.width = static_cast<int>(width);
    map.height = static_cast<int>(height);
    map.values.resize(count);
    std::memcpy(map.values.data(), bytes.data() + pos, count * 4);
    if (scale > 0.0)  // big-endian data
        for (float& v : map.values) v = std::bit_cast<float>(__builtin_bswap32(std::bit_cast<std::uint32_t>(v)));
    return map;
}

FloatMap readPfm(const std::filesystem::path& path, std::int64_t max_pixels) {
    const std::string bytes = readInputFile(path, "a PFM map", kMaxImageBytes);
    return decodePfm(bytes, path.string(), max_pixels);
}

void writePfm(const std::filesystem::path& path, const FloatMap& map) { writeFileAtomically(path, encodePfm(map)); }

FloatMap toFloatMap(const Image& image) {
    FloatMap map{image.width, image.height, std::vector<float>(image.pixels.size())};
    for (int y = 0; y < image.height; ++y)
        std::memcpy(&map.values[static_cast<std::size_t>(image.height - 1 - y) * image.width],
                    &image.pixels[static_cast<std::size_t>(y) * image.width], sizeof(float) * image.width);
    return map;
}

Image toImage(const FloatMap& map) {
    Image image(map.width, map.height);
    for (int y = 0; y < map.height; ++y)
        std::memcpy(&image.pixels[static_cast<std::size_t>(y) * map.width],
                    &map.values[static_cast<std::size_t>(map.height - 1 - y) * map.width], sizeof(float) * map.width);
    return image;
}

}  // namespace caustic
