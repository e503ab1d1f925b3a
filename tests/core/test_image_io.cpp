// Loading pictures into linear luminance, and writing PNGs: every PNG layout
// against the closed-form sRGB decode, round trips, and the bad files.

#include <gtest/gtest.h>

#include <cmath>

#include "caustic/core/io/image_io.h"
#include "caustic/core/util/error.h"
#include "test_support.h"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-function"
#endif
#include <stb/stb_image_write.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace caustic {
namespace {

using test::makePng;
using test::TempDir;

std::string bytes(std::initializer_list<int> v) {
    std::string s;
    for (int b : v) s.push_back(static_cast<char>(b));
    return s;
}

Image loadBytes(const TempDir& dir, const std::string& png, const std::string& name = "x.png") {
    test::writeBytes(dir / name, png);
    return loadLuminance(dir / name);
}

TEST(Srgb, KnownValuesAndRoundTrip) {
    EXPECT_DOUBLE_EQ(srgbToLinear(0.0), 0.0);
    EXPECT_DOUBLE_EQ(srgbToLinear(1.0), 1.0);
    EXPECT_NEAR(srgbToLinear(0.5), 0.2140411404, 1e-9);
    EXPECT_NEAR(srgbToLinear(0.04045), 0.04045 / 12.92, 1e-12);  // the linear segment's end
    for (double v = 0.0; v <= 1.0; v += 0.01) EXPECT_NEAR(linearToSrgb(srgbToLinear(v)), v, 1e-12);
}

TEST(ImageIo, Grey8) {
    TempDir dir;
    const Image img = loadBytes(dir, makePng(3, 2, 8, 0, bytes({0, 128, 255, 10, 20, 30})));
    ASSERT_EQ(img.width, 3);
    ASSERT_EQ(img.height, 2);
    EXPECT_FLOAT_EQ(img.at(0, 0), 0.0f);
    EXPECT_NEAR(img.at(1, 0), srgbToLinear(128 / 255.0), 1e-7);
    EXPECT_FLOAT_EQ(img.at(2, 0), 1.0f);
    EXPECT_NEAR(img.at(2, 1), srgbToLinear(30 / 255.0), 1e-7);  // row 1 is the second row from the top
}

TEST(ImageIo, Grey16KeepsItsPrecision) {
    TempDir dir;
    // 0x8000 and 0x8001 differ below 8-bit precision: a loader that dropped to
    // 8 bits would make them equal.
    const Image img = loadBytes(dir, makePng(2, 1, 16, 0, bytes({0x80, 0x00, 0x80, 0x01})));
    EXPECT_NEAR(img.at(0, 0), srgbToLinear(0x8000 / 65535.0), 1e-7);
    EXPECT_NEAR(img.at(1, 0), srgbToLinear(0x8001 / 65535.0), 1e-7);
    EXPECT_GT(img.at(1, 0), img.at(0, 0));
}

TEST(ImageIo, GreyAlphaCompositesOverBlack) {
    TempDir dir;
    const Image img = loadBytes(dir, makePng(2, 1, 8, 4, bytes({255, 0, 255, 51})));
    EXPECT_FLOAT_EQ(img.at(0, 0), 0.0f);          // white but transparent
    EXPECT_NEAR(img.at(1, 0), 51 / 255.0, 1e-6);  // white at 20 % coverage
}

TEST(ImageIo, RgbUsesRec709Weights) {
    TempDir dir;
    const Image img = loadBytes(dir, makePng(3, 1, 8, 2, bytes({255, 0, 0, 0, 255, 0, 0, 0, 255})));
    EXPECT_NEAR(img.at(0, 0), 0.2126, 1e-6);
    EXPECT_NEAR(img.at(1, 0), 0.7152, 1e-6);
    EXPECT_NEAR(img.at(2, 0), 0.0722, 1e-6);
}

TEST(ImageIo, Rgba8AndRgb16) {
    TempDir dir;
    const Image rgba = loadBytes(dir, makePng(1, 1, 8, 6, bytes({128, 128, 128, 255})));
    EXPECT_NEAR(rgba.at(0, 0), srgbToLinear(128 / 255.0), 1e-6);
    const Image rgb16 = loadBytes(dir, makePng(1, 1, 16, 2, bytes({0xff, 0xff, 0, 0, 0, 0})), "y.png");
    EXPECT_NEAR(rgb16.at(0, 0), 0.2126, 1e-6);
}

TEST(ImageIo, PaletteAndOneBitGrey) {
    TempDir dir;
    // Palette: index 0 black, index 1 pure green.
    const std::string plte = test::pngChunk("PLTE", bytes({0, 0, 0, 0, 255, 0}));
    const Image pal = loadBytes(dir, makePng(2, 1, 8, 3, bytes({0, 1}), plte));
    EXPECT_FLOAT_EQ(pal.at(0, 0), 0.0f);
    EXPECT_NEAR(pal.at(1, 0), 0.7152, 1e-6);
    // 1-bit grey, 8 pixels in one byte: 1010 0000 -> white, black, white, black...
    const Image bits = loadBytes(dir, makePng(8, 1, 1, 0, bytes({0xA0})), "bits.png");
    EXPECT_FLOAT_EQ(bits.at(0, 0), 1.0f);
    EXPECT_FLOAT_EQ(bits.at(1, 0), 0.0f);
    EXPECT_FLOAT_EQ(bits.at(2, 0), 1.0f);
    EXPECT_FLOAT_EQ(bits.at(7, 0), 0.0f);
}

TEST(ImageIo, Jpeg) {
    TempDir dir;
    // A flat mid-grey JPEG: lossy coding keeps a flat field to within a level.
    std::vector<unsigned char> rgb(16 * 16 * 3, 128);
    const auto path = dir / "grey.jpg";
    ASSERT_TRUE(stbi_write_jpg(path.c_str(), 16, 16, 3, rgb.data(), 95));
    const Image img = loadLuminance(path);
    ASSERT_EQ(img.width, 16);
    ASSERT_EQ(img.height, 16);
    for (float v : img.pixels)
        EXPECT_NEAR(v, srgbToLinear(128 / 255.0), srgbToLinear(129 / 255.0) - srgbToLinear(128 / 255.0));
}

TEST(ImageIo, PngRoundTrips) {
    TempDir dir;
    Image display(5, 3);
    for (std::size_t i = 0; i < display.pixels.size(); ++i) display.pixels[i] = static_cast<float>(i) / 14.0f;
    writePngGrey16(dir / "a16.png", display);
    writePngGrey8(dir / "a8.png", display);
    const Image back16 = loadLuminance(dir / "a16.png");
    const Image back8 = loadLuminance(dir / "a8.png");
    for (std::size_t i = 0; i < display.pixels.size(); ++i) {
        // The loader decodes sRGB; undo it to compare the stored code values.
        EXPECT_NEAR(linearToSrgb(back16.pixels[i]), display.pixels[i], 0.5 / 65535 + 1e-6);
        EXPECT_NEAR(linearToSrgb(back8.pixels[i]), display.pixels[i], 0.5 / 255 + 1e-6);
    }
    RgbImage rgb(2, 1);
    rgb.rgb = {255, 0, 0, 0, 0, 255};
    writePngRgb8(dir / "rgb.png", rgb);
    const Image back = loadLuminance(dir / "rgb.png");
    EXPECT_NEAR(back.at(0, 0), 0.2126, 1e-6);
    EXPECT_NEAR(back.at(1, 0), 0.0722, 1e-6);
    EXPECT_EQ(dir.files(), (std::vector<std::string>{"a16.png", "a8.png", "rgb.png"}));  // no temporaries left
}

// A picture meant to print at 1:1 carries its scale in pHYs (pixels per metre,
// unit byte 1), and still loads as the same picture; a bad scale writes nothing.
TEST(ImageIo, Grey8CarriesItsScale) {
    TempDir dir;
    Image display(4, 2);
    for (std::size_t i = 0; i < display.pixels.size(); ++i) display.pixels[i] = static_cast<float>(i) / 7.0f;
    writePngGrey8(dir / "scaled.png", display, 10.0);  // 10 pixels per mm: 254 DPI
    const std::string png = test::readBytes(dir / "scaled.png");
    const std::size_t at = png.find("pHYs");
    ASSERT_NE(at, std::string::npos);
    const auto byte = [&](std::size_t n) { return static_cast<unsigned>(static_cast<unsigned char>(png[at + 4 + n])); };
    const auto be32 = [&](std::size_t n) {
        return (byte(n) << 24) | (byte(n + 1) << 16) | (byte(n + 2) << 8) | byte(n + 3);
    };
    EXPECT_EQ(be32(0), 10000u);
    EXPECT_EQ(be32(4), 10000u);
    EXPECT_EQ(byte(8), 1u);  // the metre
    const Image back = loadLuminance(dir / "scaled.png");
    for (std::size_t i = 0; i < display.pixels.size(); ++i)
        EXPECT_NEAR(linearToSrgb(back.pixels[i]), display.pixels[i], 0.5 / 255 + 1e-6);
    EXPECT_EQ(encodePngGrey8(display).find("pHYs"), std::string::npos);  // no scale: no chunk
    EXPECT_THROW(writePngGrey8(dir / "bad.png", display, -1.0), InputError);
    EXPECT_THROW(writePngGrey8(dir / "bad.png", display, std::nan("")), InputError);
    EXPECT_FALSE(std::filesystem::exists(dir / "bad.png"));
}

void expectInputError(const std::filesystem::path& path, const std::string& fragment) {
    try {
        loadLuminance(path);
        FAIL() << "no error for " << path;
    } catch (const InputError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find(path.string()), std::string::npos) << what;  // the message names the file
        EXPECT_NE(what.find(fragment), std::string::npos) << what;
        EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
}

TEST(ImageIoBadInput, MissingFileNonImageEmpty) {
    TempDir dir;
    expectInputError(dir / "nope.png", "no such file");
    test::writeBytes(dir / "text.png", "this is not a picture\n");
    expectInputError(dir / "text.png", "not a PNG or JPEG");
    test::writeBytes(dir / "empty.png", "");
    expectInputError(dir / "empty.png", "empty");
    expectInputError(dir.path(), "directory");
}

TEST(ImageIoBadInput, TruncatedPng) {
    TempDir dir;
    std::string rows(64 * 64, '\0');
    for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = static_cast<char>(i * 7);
    const std::string png = makePng(64, 64, 8, 0, rows);
    for (std::size_t keep : {png.size() / 2, png.size() - 20, std::size_t(40)}) {
        test::writeBytes(dir / "cut.png", png.substr(0, keep));
        expectInputError(dir / "cut.png", "PNG");
    }
}

TEST(ImageIoBadInput, TruncatedJpegAtEveryLengthIsRefusedOrDecoded) {
    TempDir dir;
    // Detail in every block, so that each cut lands inside real entropy-coded data.
    std::vector<unsigned char> rgb(48 * 40 * 3);
    for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<unsigned char>((i * 37) ^ (i >> 5));
    const auto whole = dir / "whole.jpg";
    ASSERT_TRUE(stbi_write_jpg(whole.c_str(), 48, 40, 3, rgb.data(), 90));
    const std::string bytes = test::readBytes(whole);
    int refused = 0;
    for (std::size_t keep = 1; keep < bytes.size(); keep += 7) {
        test::writeBytes(dir / "cut.jpg", bytes.substr(0, keep));
        try {
            const Image img = loadLuminance(dir / "cut.jpg");
            EXPECT_EQ(img.width, 48);  // stb fills a cut scan with what it has
        } catch (const InputError& e) {
            ++refused;
            EXPECT_NE(std::string(e.what()).find("cut.jpg: "), std::string::npos) << e.what();
        }
    }
    EXPECT_GT(refused, 0);
}

TEST(ImageIoBadInput, TooSmallForTheTargetRefusedFromTheHeader) {
    TempDir dir;
    test::writeBytes(dir / "small.png", makePng(10, 40, 8, 0, std::string(400, '\x80')));
    EXPECT_NO_THROW(loadLuminance(dir / "small.png"));
    ImageLoadOptions o;
    o.min_side_px = 11;
    o.why_min_side = "the SSIM window";
    EXPECT_NE(test::inputErrorOf([&] {
                  loadLuminance(dir / "small.png", o);
              }).find("small.png: image is 10 x 40 pixels; at least 11 x 11 are needed (the SSIM window)"),
              std::string::npos);
}

TEST(ImageIoBadInput, ZeroSizePng) {
    TempDir dir;
    test::writeBytes(dir / "zero.png", test::pngHeaderOnly(0, 10) + test::pngChunk("IEND", ""));
    expectInputError(dir / "zero.png", "zero size");
}

TEST(ImageIoBadInput, HugeHeaderRefusedBeforeAllocating) {
    TempDir dir;
    // 10^5 x 10^5 grey pixels would be 40 GB as floats; the header alone must
    // be enough to refuse it (under ASan, a 40 GB allocation would abort).
    test::writeBytes(dir / "huge.png", test::pngHeaderOnly(100000, 100000) + test::pngChunk("IEND", ""));
    expectInputError(dir / "huge.png", "limit");
    // The same with image data following, as a real file would have.
    test::writeBytes(dir / "huge2.png", test::pngHeaderOnly(100000, 100000, 16, 6) +
                                            test::pngChunk("IDAT", std::string(100, 'x')) + test::pngChunk("IEND", ""));
    expectInputError(dir / "huge2.png", "limit");
}

}  // namespace
}  // namespace caustic
