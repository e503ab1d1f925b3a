#pragma once
// Line plots as SVG, with real axes: ticks at "nice" numbers (1, 2 or 5 times a
// power of ten, Heckbert's rule in Graphics Gems I), labelled with as many
// decimals as the step needs, grid lines, axis titles and a legend. The SVG is
// a standalone document (XML declaration, width/height in px, a viewBox), so a
// browser shows it through <img> and any XML parser reads it.

#include <string>
#include <vector>

namespace caustic::report {

// The nice number nearest `x` (round) or the smallest nice number >= x (not
// round): 1, 2, 5 or 10 times a power of ten. x must be positive and finite.
double niceNumber(double x, bool round);

// Ticks covering [lo, hi]: the range's nice span divided into about
// `max_ticks` nice steps; the first tick is the largest multiple of the step
// <= lo, the last the smallest >= hi. A degenerate range (lo == hi) is widened
// by one unit of its magnitude (or to [lo - 1, lo + 1] at zero).
struct AxisTicks {
    double lo = 0.0;  // the axis's ends: the first and last tick
    double hi = 1.0;
    double step = 0.1;
    int decimals = 1;  // digits after the point that tell the ticks apart
    std::vector<double> values;
};
AxisTicks niceTicks(double lo, double hi, int max_ticks = 6);

// A tick label: `decimals` digits after the point; values that need more than
// 6 significant digits or are tiny or huge are written with an exponent.
std::string formatTick(double value, int decimals);

// The labels of an axis's ticks. When the ticks are all tiny or huge (the
// largest |tick| below 1e-3 or at least 1e5) a common power of ten is taken
// out, `exponent`, and the axis title says "(x 10^exponent)".
struct TickLabels {
    std::vector<std::string> text;
    int exponent = 0;
};
TickLabels tickLabels(const AxisTicks& ticks);

struct PlotSeries {
    std::string name;          // in the legend
    std::vector<double> x, y;  // the same length; non-finite points break the line
    std::string colour = "#1f77b4";
    bool markers = false;  // a dot at every point as well
};

struct LinePlot {
    std::string title;
    std::string x_label, y_label;  // with their units, e.g. "sweep", "energy E"
    std::vector<PlotSeries> series;
    int width_px = 640;
    int height_px = 360;
    bool log_y = false;  // the y axis in decades (every y must be > 0)
};

// Where data land: the plotting rectangle in px and the axes' ticks.
struct PlotFrame {
    double left_px = 0.0, top_px = 0.0, width_px = 0.0, height_px = 0.0;
    AxisTicks x, y;  // for log_y, y's ticks are in log10(y)
    bool log_y = false;
    double xPx(double x) const;
    double yPx(double y) const;
};

// The frame a plot is drawn in (from its data's range). Throws InputError for
// a plot without a finite point, series of unequal lengths, or log_y with y <= 0.
PlotFrame plotFrame(const LinePlot& plot);

// The whole SVG document.
std::string svgLinePlot(const LinePlot& plot);

// Text with &, <, >, " and ' escaped for XML and HTML.
std::string xmlEscape(const std::string& text);

}  // namespace caustic::report
