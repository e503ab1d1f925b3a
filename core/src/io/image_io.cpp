#include "caustic/core/io/image_io.h"

#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <csetjmp>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/user_files.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"

#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_STATIC
#define STBI_ONLY_JPEG
#define STBI_NO_STDIO
#define STBI_NO_LINEAR
#define STBI_NO_HDR
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#endif
#include <stb/stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace caustic {
namespace {

// --- PNG decoding through libpng. libpng reports errors by longjmp, so the
// functions that call it hold only trivially destructible locals; buffers are
// owned by the caller.

struct PngSource {
    const unsigned char* data;
    std::size_t size;
    std::size_t pos;
};

struct PngError {
    char message[256];
};

void pngRead(png_structp png, png_bytep out, png_size_t length) {
    auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
    if (src->pos + length > src->size) png_error(png, "unexpected end of file (truncated PNG)");
    std::memcpy(out, src->data + src->pos, length);
    src->pos += length;
}

void pngOnError(png_structp png, png_const_charp message) {
    auto* err = static_cast<PngError*>(png_get_error_ptr(png));
    std::snprintf(err->message, sizeof err->message, "%s", message);
    std::longjmp(png_jmpbuf(png), 1);
}

void pngOnWarning(png_structp, png_const_charp) {}

struct PngLayout {
    png_uint_32 width;
    png_uint_32 height;
    int channels;   // after expansion: 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA
    int bit_depth;  // 8 or 16
    std::size_t row_bytes;
};

// Reads the header and sets up expansion to 8/16-bit grey/GA/RGB/RGBA.
bool pngReadHeader(png_structp png, png_infop info, PngLayout* layout) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_read_info(png, info);
    int bit_depth = 0, color_type = 0;
    png_get_IHDR(png, info, &layout->width, &layout->height, &bit_depth, &color_type, nullptr, nullptr, nullptr);
    if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
    if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    layout->channels = png_get_channels(png, info);
    layout->bit_depth = png_get_bit_depth(png, info);
    layout->row_bytes = png_get_rowbytes(png, info);
    return true;
}

bool pngReadRows(png_structp png, png_infop info, png_bytepp rows) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_read_image(png, rows);
    png_read_end(png, info);
    return true;
}

struct PngReadGuard {
    png_structp png = nullptr;
    png_infop info = nullptr;
    ~PngReadGuard() { png_destroy_read_struct(&png, info ? &info : nullptr, nullptr); }
};

// Builds the sRGB decoding table for `levels` code values.
std::vector<float> srgbTable(int levels) {
    std::vector<float> table(levels);
    for (int i = 0; i < levels; ++i) table[i] = static_cast<float>(srgbToLinear(double(i) / (levels - 1)));
    return table;
}

std::uint32_t bigEndian32(const unsigned char* p) {
    return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

void checkSize(const std::string& name, std::uint64_t width, std::uint64_t height, const ImageLoadOptions& options) {
    if (width == 0 || height == 0) throw InputError(name + ": image has zero size");
    if (width * height > static_cast<std::uint64_t>(options.max_pixels))
        throw InputError(name + ": image is " + std::to_string(width) + " x " + std::to_string(height) +
                         " pixels, more than the limit of " + std::to_string(options.max_pixels));
    const auto side = static_cast<std::uint64_t>(std::max(options.min_side_px, 1));
    if (width < side || height < side)
        throw InputError(name + ": image is " + std::to_string(width) + " x " + std::to_string(height) +
                         " pixels; at least " + std::to_string(side) + " x " + std::to_string(side) + " are needed" +
                         (options.why_min_side.empty() ? std::string() : " (" + options.why_min_side + ")"));
}

Image decodePng(const std::filesystem::path& path, const std::string& bytes, const ImageLoadOptions& options) {
    const std::string name = path.string();
    // The PNG standard puts IHDR first: refuse an impossible size from its
    // bytes, before libpng reads on or anything is allocated.
    const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
    if (bytes.size() >= 24 && std::memcmp(b + 12, "IHDR", 4) == 0)
        checkSize(name, bigEndian32(b + 16), bigEndian32(b + 20), options);
    PngError err{};
    PngReadGuard guard;
    guard.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &err, pngOnError, pngOnWarning);
    if (!guard.png) throw std::bad_alloc();
    guard.info = png_create_info_struct(guard.png);
    if (!guard.info) throw std::bad_alloc();
    PngSource src{reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), 0};
    png_set_read_fn(guard.png, &src, pngRead);
    // Dimensions are checked by us below, against our own limit, before allocating.
    png_set_user_limits(guard.png, 0x7fffffff, 0x7fffffff);

    PngLayout layout{};
    if (!pngReadHeader(guard.png, guard.info, &layout)) throw InputError(name + ": not a valid PNG: " + err.message);
    checkSize(name, layout.width, layout.height, options);

    std::vector<unsigned char> buffer(layout.row_bytes * layout.height);
    std::vector<png_bytep> rows(layout.height);
    for (png_uint_32 y = 0; y < layout.height; ++y) rows[y] = buffer.data() + y * layout.row_bytes;
    if (!pngReadRows(guard.png, guard.info, rows.data()))
        throw InputError(name + ": corrupt or truncated PNG: " + err.message);

    const int w = static_cast<int>(layout.width), h = static_cast<int>(layout.height);
    const int c = layout.channels;
    const bool wide = layout.bit_depth == 16;
    const std::vector<float> table = srgbTable(wide ? 65536 : 256);
    const float alpha_scale = wide ? 1.0f / 65535.0f : 1.0f / 255.0f;
    Image image(w, h);
    for (int y = 0; y < h; ++y) {
        const unsigned char* row = rows[y];
        for (int x = 0; x < w; ++x) {
            auto sample = [&](int k) -> unsigned {
                const std::size_t i = static_cast<std::size_t>(x) * c + k;
                return wide ? (unsigned(row[2 * i]) << 8) | row[2 * i + 1] : row[i];
            };
            double lum;
            float alpha = 1.0f;
            if (c <= 2) {
                lum = table[sample(0)];
                if (c == 2) alpha = sample(1) * alpha_scale;
            } else {
                lum = luminanceFromLinearRgb(table[sample(0)], table[sample(1)], table[sample(2)]);
                if (c == 4) alpha = sample(3) * alpha_scale;
            }
            image.at(x, y) = static_cast<float>(lum) * alpha;
        }
    }
    return image;
}

Image decodeJpeg(const std::filesystem::path& path, const std::string& bytes, const ImageLoadOptions& options) {
    const std::string name = path.string();
    const auto* data = reinterpret_cast<const stbi_uc*>(bytes.data());
    const int size = static_cast<int>(bytes.size());
    int w = 0, h = 0, c = 0;
    if (!stbi_info_from_memory(data, size, &w, &h, &c))
        throw InputError(name + ": not a valid JPEG: " + stbi_failure_reason());
    checkSize(name, static_cast<std::uint64_t>(std::max(w, 0)), static_cast<std::uint64_t>(std::max(h, 0)), options);
    stbi_uc* pixels = stbi_load_from_memory(data, size, &w, &h, &c, 0);
    if (!pixels) throw InputError(name + ": corrupt JPEG: " + stbi_failure_reason());
    const std::vector<float> table = srgbTable(256);
    Image image(w, h);
    for (std::size_t i = 0; i < image.pixels.size(); ++i) {
        const stbi_uc* p = pixels + i * c;
        image.pixels[i] =
            c >= 3 ? static_cast<float>(luminanceFromLinearRgb(table[p[0]], table[p[1]], table[p[2]])) : table[p[0]];
    }
    stbi_image_free(pixels);
    return image;
}

// --- PNG encoding.

void pngWrite(png_structp png, png_bytep data, png_size_t length) {
    auto* out = static_cast<std::string*>(png_get_io_ptr(png));
    out->append(reinterpret_cast<const char*>(data), length);
}

void pngFlush(png_structp) {}

bool pngWriteAll(png_structp png, png_infop info, int width, int height, int bit_depth, int color_type, png_bytepp rows,
                 png_uint_32 pixels_per_metre) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_set_IHDR(png, info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    if (pixels_per_metre > 0) png_set_pHYs(png, info, pixels_per_metre, pixels_per_metre, PNG_RESOLUTION_METER);
    png_write_info(png, info);
    png_write_image(png, rows);
    png_write_end(png, info);
    return true;
}

std::string encodePng(int width, int height, int bit_depth, int color_type, int channels,
                      std::vector<unsigned char>& buffer, double pixels_per_mm = 0.0) {
    if (width <= 0 || height <= 0) throw InputError("cannot write an empty image as PNG");
    PngError err{};
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &err, pngOnError, pngOnWarning);
    if (!png) throw std::bad_alloc();
    png_infop info = png_create_info_struct(png);
    std::string out;
    png_set_write_fn(png, &out, pngWrite, pngFlush);
    const std::size_t row_bytes = static_cast<std::size_t>(width) * channels * (bit_depth / 8);
    std::vector<png_bytep> rows(height);
    for (int y = 0; y < height; ++y) rows[y] = buffer.data() + y * row_bytes;
    const bool ok = info && pngWriteAll(png, info, width, height, bit_depth, color_type, rows.data(),
                                        static_cast<png_uint_32>(std::lround(std::max(0.0, pixels_per_mm) * 1000.0)));
    png_destroy_write_struct(&png, info ? &info : nullptr);
    if (!ok) throw std::runtime_error(std::string("PNG encoding failed: ") + err.message);
    return out;
}

unsigned quantise(float v, unsigned levels) {
    const double c = std::isfinite(v) ? std::clamp(double(v), 0.0, 1.0) : 0.0;
    return static_cast<unsigned>(std::lround(c * (levels - 1)));
}

}  // namespace

Image loadLuminance(const std::filesystem::path& path, const ImageLoadOptions& options) {
    const std::string bytes = readInputFile(path, "an image", kMaxImageBytes);
    static constexpr std::array<unsigned char, 8> kPngSignature{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
    if (bytes.empty()) throw InputError(path.string() + ": file is empty, not an image");
    if (bytes.size() >= 8 && std::memcmp(b, kPngSignature.data(), 8) == 0) return decodePng(path, bytes, options);
    if (bytes.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return decodeJpeg(path, bytes, options);
    throw InputError(path.string() + ": not a PNG or JPEG image");
}

std::string encodePngGrey8(const Image& display, double pixels_per_mm) {
    if (!(pixels_per_mm >= 0.0 && pixels_per_mm <= 1e6))  // pHYs holds 32 bits of pixels per metre
        throw InputError("a PNG's scale must be in [0, 1e6] pixels per mm, got " + general(pixels_per_mm));
    std::vector<unsigned char> buffer(display.pixels.size());
    for (std::size_t i = 0; i < buffer.size(); ++i)
        buffer[i] = static_cast<unsigned char>(quantise(display.pixels[i], 256));
    return encodePng(display.width, display.height, 8, PNG_COLOR_TYPE_GRAY, 1, buffer, pixels_per_mm);
}

std::string encodePngGrey16(const Image& display) {
    std::vector<unsigned char> buffer(display.pixels.size() * 2);
    for (std::size_t i = 0; i < display.pixels.size(); ++i) {
        const unsigned v = quantise(display.pixels[i], 65536);
        buffer[2 * i] = static_cast<unsigned char>(v >> 8);  // PNG is big-endian
        buffer[2 * i + 1] = static_cast<unsigned char>(v & 0xff);
    }
    return encodePng(display.width, display.height, 16, PNG_COLOR_TYPE_GRAY, 1, buffer);
}

std::string encodePngRgb8(const RgbImage& image) {
    std::vector<unsigned char> buffer(image.rgb.begin(), image.rgb.end());
    return encodePng(image.width, image.height, 8, PNG_COLOR_TYPE_RGB, 3, buffer);
}

void writePngGrey8(const std::filesystem::path& path, const Image& display, double pixels_per_mm) {
    writeFileAtomically(path, encodePngGrey8(display, pixels_per_mm));
}
void writePngGrey16(const std::filesystem::path& path, const Image& display) {
    writeFileAtomically(path, encodePngGrey16(display));
}
void writePngRgb8(const std::filesystem::path& path, const RgbImage& image) {
    writeFileAtomically(path, encodePngRgb8(image));
}

}  // namespace caustic
