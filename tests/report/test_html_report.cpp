// The report's pictures of a surface (orientation, shading against closed
// forms, the colour map and its scale) and the HTML page (self-contained,
// escaped, pictures only by relative paths).
#include <gtest/gtest.h>

#include <cmath>

#include "caustic/core/util/error.h"
#include "caustic/report/html_report.h"
#include "caustic/report/surface_pictures.h"
#include "caustic/report/svg_plot.h"
#include "report/xml_reader.h"

namespace caustic {
namespace {

// T = a x + b y + 5 on n x n samples of 0.1 mm.
Surface plane(int n, double a, double b) {
    Surface s = makeSlab(n, n, 0.1, 5.0);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d p = s.sampleMm(i, j);
            s.at(i, j) = static_cast<float>(a * p.x() + b * p.y() + 5.0);
        }
    return s;
}

TEST(SurfacePictures, ViridisEndsAndScale) {
    EXPECT_EQ(report::viridis(0.0), (std::array<std::uint8_t, 3>{0x44, 0x01, 0x54}));
    EXPECT_EQ(report::viridis(1.0), (std::array<std::uint8_t, 3>{0xfd, 0xe7, 0x25}));
    EXPECT_EQ(report::viridis(-3.0), report::viridis(0.0));
    EXPECT_EQ(report::viridis(7.0), report::viridis(1.0));
    // Its lightness rises all the way (what makes it readable in grey).
    double last = -1.0;
    for (int k = 0; k <= 100; ++k) {
        const auto c = report::viridis(k / 100.0);
        const double y = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        EXPECT_GT(y, last - 0.6) << k;  // within rounding
        last = y;
    }
}

TEST(SurfacePictures, HeightMapIsSeenWithPlusYUp) {
    const Surface s = plane(40, 0.0, 0.5);  // thicker towards +y
    const RgbImage img = report::heightMapPicture(s, 5.0, 7.0);
    ASSERT_EQ(img.width, 40);
    ASSERT_EQ(img.height, 40);
    // The top row (largest y, T near 7) is yellow, the bottom row dark purple.
    const auto top = report::viridis((5.0 + 0.5 * 3.95 - 5.0) / 2.0);
    const auto bottom = report::viridis((5.0 + 0.5 * 0.05 - 5.0) / 2.0);
    for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(img.rgb[c], top[c]);
        EXPECT_EQ(img.rgb[(39 * 40) * 3 + c], bottom[c]);
    }
}

TEST(SurfacePictures, ReliefShadingOfTiltedPlanesIsLambert) {
    // Light from the upper left at 45 degrees: l = (0.5, -0.5, sqrt(1/2)) in (x right, y up, out).
    // The milled face is z = -T: for T = a x its normal is (a, 0, 1) / sqrt(1 + a^2).
    const double a = 0.5;
    const Image rx = report::shadedRelief(plane(30, a, 0.0));
    const double expected_x = (0.5 * a + std::sqrt(0.5)) / std::sqrt(1 + a * a);
    const Image ry = report::shadedRelief(plane(30, 0.0, a));
    const double expected_y = (-0.5 * a + std::sqrt(0.5)) / std::sqrt(1 + a * a);
    for (int r = 1; r < 29; ++r)
        for (int c = 1; c < 29; ++c) {
            EXPECT_NEAR(rx.at(c, r), expected_x, 1e-5);
            EXPECT_NEAR(ry.at(c, r), expected_y, 1e-5);
        }
    // A flat slab: n = (0, 0, 1), shade = sin 45.
    const Image flat = report::shadedRelief(plane(30, 0.0, 0.0));
    EXPECT_NEAR(flat.at(15, 15), std::sqrt(0.5), 1e-6);
    // Large surfaces are averaged down to the longest side asked for.
    report::ReliefOptions o;
    o.max_side_px = 16;
    const Image small = report::shadedRelief(plane(40, a, 0.0), o);
    EXPECT_EQ(small.width, 14);  // blocks of 3
    EXPECT_NEAR(small.at(7, 7), expected_x, 1e-5);
}

TEST(SurfacePictures, ColourBarIsWellFormedWithTicksInRange) {
    const std::string svg = report::svgColourBar(3.0, 17.64, "T (mm)");
    const auto doc = test::XmlReader::parse(svg);
    std::vector<std::string> ticks;
    bool label = false;
    for (const auto& e : doc) {
        if (e.name == "text" && e.attributes.count("class") && e.attributes.at("class") == "tick")
            ticks.push_back(e.text);
        if (e.name == "text" && e.text == "T (mm)") label = true;
    }
    EXPECT_TRUE(label);
    EXPECT_EQ(ticks, (std::vector<std::string>{"5", "10", "15"}));  // step 5 on [0, 20], only those on the bar
}

TEST(HtmlReport, SelfContainedEscapedAndRelative) {
    report::HtmlReport r;
    r.title = "Lens <camera>";
    r.warnings = {"deeper than the stock: 17.6 mm > 10 mm"};
    report::HtmlSection s;
    s.id = "design";
    s.title = "Design";
    s.blocks.push_back(report::HtmlParagraph{"a & b"});
    s.blocks.push_back(report::HtmlFigures{{{"design/caustic.png", "caustic", 0}, {"report/plot.svg", "plot", 320}}});
    s.blocks.push_back(report::HtmlTable{{"name", "value"}, {{{"PSNR", "23.2 dB"}}, {{"<x>", "1"}, true}}});
    r.sections.push_back(s);
    const std::string html = report::renderHtml(r);
    EXPECT_NE(html.find("<title>Lens &lt;camera&gt;</title>"), std::string::npos);
    EXPECT_NE(html.find("<p>a &amp; b</p>"), std::string::npos);
    EXPECT_NE(html.find("<td>&lt;x&gt;</td>"), std::string::npos);
    EXPECT_NE(html.find("<tr class=\"bad\"><td>&lt;x&gt;</td>"), std::string::npos);
    EXPECT_NE(html.find("deeper than the stock"), std::string::npos);
    EXPECT_NE(html.find("src=\"design/caustic.png\""), std::string::npos);
    EXPECT_NE(html.find("width=\"320\""), std::string::npos);
    EXPECT_NE(html.find("id=\"image-check\""), std::string::npos);
    // Nothing from elsewhere: no links to style sheets or scripts, no URLs.
    EXPECT_EQ(html.find("<link"), std::string::npos);
    EXPECT_EQ(html.find("<script src"), std::string::npos);
    EXPECT_EQ(html.find("http:"), std::string::npos);
    EXPECT_EQ(html.find("https:"), std::string::npos);
    EXPECT_EQ(report::imageSources(r), (std::vector<std::string>{"design/caustic.png", "report/plot.svg"}));

    for (const std::string bad :
         {"/etc/x.png", "../x.png", "a/../../x.png", "http://example.com/x.png", "data:x", ""}) {
        report::HtmlReport b = r;
        std::get<report::HtmlFigures>(b.sections[0].blocks[1]).images[0].src = bad;
        EXPECT_THROW(report::renderHtml(b), InputError) << bad;
    }
}

}  // namespace
}  // namespace caustic
