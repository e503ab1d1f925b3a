// The SVG line plots: nice-number ticks (closed forms), well-formed documents,
// and the data drawn where the axes say.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "caustic/core/util/error.h"
#include "caustic/report/svg_plot.h"
#include "report/xml_reader.h"

namespace caustic {
namespace {

using report::niceNumber;
using report::niceTicks;
using test::XmlElement;
using test::XmlReader;

std::vector<std::pair<double, double>> polylinePoints(const XmlElement& e) {
    std::vector<std::pair<double, double>> out;
    std::istringstream in(e.attributes.at("points"));
    std::string pair;
    while (in >> pair) {
        const std::size_t comma = pair.find(',');
        out.emplace_back(std::stod(pair.substr(0, comma)), std::stod(pair.substr(comma + 1)));
    }
    return out;
}

std::vector<const XmlElement*> named(const std::vector<XmlElement>& all, const std::string& name) {
    std::vector<const XmlElement*> out;
    for (const XmlElement& e : all)
        if (e.name == name) out.push_back(&e);
    return out;
}

TEST(SvgPlot, NiceNumbersAreOneTwoOrFiveTimesAPowerOfTen) {
    EXPECT_DOUBLE_EQ(niceNumber(0.37, true), 0.5);
    EXPECT_DOUBLE_EQ(niceNumber(1.4, true), 1.0);
    EXPECT_DOUBLE_EQ(niceNumber(2.9, true), 2.0);
    EXPECT_DOUBLE_EQ(niceNumber(7.0, true), 10.0);
    EXPECT_DOUBLE_EQ(niceNumber(3.0, false), 5.0);
    EXPECT_DOUBLE_EQ(niceNumber(1.0, false), 1.0);
    EXPECT_DOUBLE_EQ(niceNumber(10.5, false), 20.0);
    EXPECT_DOUBLE_EQ(niceNumber(150.0, false), 200.0);
    EXPECT_NEAR(niceNumber(0.0042, false), 0.005, 1e-15);
}

TEST(SvgPlot, TicksOfKnownRanges) {
    const auto a = niceTicks(0.0, 200.0, 7);
    EXPECT_DOUBLE_EQ(a.step, 50.0);
    EXPECT_EQ(a.values, (std::vector<double>{0, 50, 100, 150, 200}));
    EXPECT_EQ(a.decimals, 0);

    const auto b = niceTicks(0.013, 0.872, 6);
    EXPECT_DOUBLE_EQ(b.step, 0.2);
    ASSERT_EQ(b.values.size(), 6u);
    EXPECT_DOUBLE_EQ(b.lo, 0.0);
    EXPECT_NEAR(b.hi, 1.0, 1e-12);
    EXPECT_EQ(b.decimals, 1);

    const auto c = niceTicks(-3.2, 17.9, 6);
    EXPECT_DOUBLE_EQ(c.step, 10.0);
    EXPECT_EQ(c.values, (std::vector<double>{-10, 0, 10, 20}));

    const auto d = niceTicks(5.0, 5.0, 6);  // degenerate: widened to [4, 6]
    EXPECT_DOUBLE_EQ(d.step, 0.5);
    EXPECT_DOUBLE_EQ(d.lo, 4.0);
    EXPECT_DOUBLE_EQ(d.hi, 6.0);
    EXPECT_EQ(d.decimals, 1);

    EXPECT_EQ(report::formatTick(0.2, 1), "0.2");
    EXPECT_EQ(report::formatTick(-10.0, 0), "-10");
    EXPECT_EQ(report::formatTick(2.5e-6, 7), "2.5e-06");
}

TEST(SvgPlot, TicksCoverAnyRangeWithNiceEvenSteps) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> exponent(-8.0, 8.0), u(-1.0, 1.0);
    for (int k = 0; k < 2000; ++k) {
        const double scale = std::pow(10.0, exponent(rng));
        double lo = u(rng) * scale, hi = u(rng) * scale;
        if (lo > hi) std::swap(lo, hi);
        const auto t = niceTicks(lo, hi, 6);
        ASSERT_GE(t.values.size(), 2u);
        ASSERT_LE(t.values.size(), 12u) << lo << " " << hi;
        EXPECT_LE(t.lo, lo + 1e-9 * std::abs(t.step));
        EXPECT_GE(t.hi, hi - 1e-9 * std::abs(t.step));
        // The step is 1, 2 or 5 times a power of ten.
        const double m = t.step / std::pow(10.0, std::floor(std::log10(t.step) + 1e-12));
        EXPECT_TRUE(std::abs(m - 1) < 1e-9 || std::abs(m - 2) < 1e-9 || std::abs(m - 5) < 1e-9) << t.step;
        for (std::size_t i = 1; i < t.values.size(); ++i)
            EXPECT_NEAR(t.values[i] - t.values[i - 1], t.step, 1e-9 * t.step);
        // Each tick is a whole multiple of the step, and the labels tell them apart.
        for (double v : t.values) EXPECT_NEAR(v / t.step, std::round(v / t.step), 1e-6);
        const report::TickLabels labels = report::tickLabels(t);
        ASSERT_EQ(labels.text.size(), t.values.size());
        for (std::size_t i = 1; i < t.values.size(); ++i) EXPECT_NE(labels.text[i], labels.text[i - 1]);
        // And each label, times the common power of ten, is its tick.
        for (std::size_t i = 0; i < t.values.size(); ++i)
            EXPECT_NEAR(std::stod(labels.text[i]) * std::pow(10.0, labels.exponent), t.values[i], 1e-6 * t.step);
    }
}

TEST(SvgPlot, TheDocumentIsWellFormedAndThePointsAreWhereTheAxesSay) {
    report::LinePlot plot;
    plot.title = "a < b & \"c\"";
    plot.x_label = "sweep";
    plot.y_label = "energy";
    report::PlotSeries s;
    s.name = "E";
    for (int k = 0; k <= 10; ++k) {
        s.x.push_back(k);
        s.y.push_back(k * k);
    }
    plot.series.push_back(s);
    const std::string svg = report::svgLinePlot(plot);
    const std::vector<XmlElement> doc = XmlReader::parse(svg);
    ASSERT_FALSE(doc.empty());
    EXPECT_EQ(doc[0].name, "svg");
    EXPECT_EQ(doc[0].attributes.at("width"), "640");
    EXPECT_EQ(doc[0].attributes.at("height"), "360");
    EXPECT_EQ(doc[0].attributes.at("xmlns"), "http://www.w3.org/2000/svg");
    bool title = false;
    for (const XmlElement& e : doc)
        if (e.name == "text" && e.attributes.count("class") && e.attributes.at("class") == "title")
            title = e.text == "a < b & \"c\"";
    EXPECT_TRUE(title);

    const report::PlotFrame f = report::plotFrame(plot);
    EXPECT_DOUBLE_EQ(f.x.lo, 0.0);
    EXPECT_DOUBLE_EQ(f.x.hi, 10.0);
    EXPECT_DOUBLE_EQ(f.y.lo, 0.0);
    EXPECT_DOUBLE_EQ(f.y.hi, 100.0);
    const auto lines = named(doc, "polyline");
    ASSERT_EQ(lines.size(), 1u);
    const auto pts = polylinePoints(*lines[0]);
    ASSERT_EQ(pts.size(), 11u);
    for (int k = 0; k <= 10; ++k) {
        EXPECT_NEAR(pts[k].first, f.left_px + k / 10.0 * f.width_px, 0.006);
        EXPECT_NEAR(pts[k].second, f.top_px + f.height_px * (1.0 - k * k / 100.0), 0.006);
    }
    // The corners: (0, 0) bottom left, (10, 100) top right of the plotting rectangle.
    EXPECT_NEAR(pts.front().first, f.left_px, 0.006);
    EXPECT_NEAR(pts.front().second, f.top_px + f.height_px, 0.006);
    EXPECT_NEAR(pts.back().first, f.left_px + f.width_px, 0.006);
    EXPECT_NEAR(pts.back().second, f.top_px, 0.006);
    // One labelled tick per tick value on each axis.
    std::vector<std::string> labels;
    for (const XmlElement& e : doc)
        if (e.name == "text" && e.attributes.count("class") && e.attributes.at("class") == "tick")
            labels.push_back(e.text);
    EXPECT_EQ(labels, (std::vector<std::string>{"0", "2", "4", "6", "8", "10", "0", "20", "40", "60", "80", "100"}));
}

TEST(SvgPlot, TinyAndHugeTicksShareAPowerOfTen) {
    // An annealing energy: 9.49e-5 .. 1.01e-4, ticks every 2e-6.
    const auto t = niceTicks(9.488e-5, 1.0118e-4, 6);
    EXPECT_NEAR(t.step, 2e-6, 1e-18);
    const report::TickLabels l = report::tickLabels(t);
    EXPECT_EQ(l.exponent, -4);
    EXPECT_EQ(l.text, (std::vector<std::string>{"0.94", "0.96", "0.98", "1.00", "1.02"}));
    const report::TickLabels big = report::tickLabels(niceTicks(0.0, 3.2e6, 5));
    EXPECT_EQ(big.exponent, 6);
    EXPECT_EQ(big.text, (std::vector<std::string>{"0", "1", "2", "3", "4"}));
    const report::TickLabels plain = report::tickLabels(niceTicks(-6.05, -5.88, 6));
    EXPECT_EQ(plain.exponent, 0);
    EXPECT_EQ(plain.text.front(), "-6.05");

    report::LinePlot plot;
    plot.y_label = "E";
    plot.series.push_back({"E", {0, 1}, {9.488e-5, 1.0118e-4}, "#000000", false});
    const auto doc = XmlReader::parse(report::svgLinePlot(plot));
    bool titled = false;
    for (const XmlElement& e : doc)
        if (e.name == "text" && e.attributes.count("class") && e.attributes.at("class") == "y-label")
            titled = e.text == "E (x 10^-4)";
    EXPECT_TRUE(titled);
}

TEST(SvgPlot, GapsLegendsAndLogarithmicAxes) {
    report::LinePlot plot;
    plot.y_label = "log-likelihood";
    plot.log_y = true;
    report::PlotSeries a, b;
    a.name = "first";
    b.name = "second";
    b.colour = "#d62728";
    for (int k = 0; k <= 4; ++k) {
        a.x.push_back(k);
        a.y.push_back(k == 2 ? std::nan("") : std::pow(10.0, k));
        b.x.push_back(k);
        b.y.push_back(100.0);
    }
    plot.series = {a, b};
    const auto doc = XmlReader::parse(report::svgLinePlot(plot));
    const auto lines = named(doc, "polyline");
    ASSERT_EQ(lines.size(), 3u);  // the NaN breaks the first series in two
    const report::PlotFrame f = report::plotFrame(plot);
    EXPECT_DOUBLE_EQ(f.y.lo, 0.0);
    EXPECT_DOUBLE_EQ(f.y.hi, 4.0);
    // 100 is half way up four decades.
    for (const auto& [x, y] : polylinePoints(*lines[2])) EXPECT_NEAR(y, f.top_px + f.height_px / 2, 0.006);
    bool legend = false;
    for (const XmlElement& e : doc)
        if (e.name == "g" && e.attributes.count("class") && e.attributes.at("class") == "legend") legend = true;
    EXPECT_TRUE(legend);

    report::LinePlot bad;
    report::PlotSeries u;
    u.x = {1, 2};
    u.y = {1};
    bad.series = {u};
    EXPECT_THROW(report::plotFrame(bad), InputError);
    u.y = {std::nan(""), std::nan("")};
    bad.series = {u};
    EXPECT_THROW(report::plotFrame(bad), InputError);
    u.y = {1.0, -1.0};
    bad.series = {u};
    bad.log_y = true;
    EXPECT_THROW(report::plotFrame(bad), InputError);
}

}  // namespace
}  // namespace caustic
