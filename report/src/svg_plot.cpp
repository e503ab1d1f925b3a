#include "caustic/report/svg_plot.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"

namespace caustic::report {
namespace {}  // namespace

double niceNumber(double x, bool round) {
    assert(x > 0.0 && std::isfinite(x));
    const double e = std::floor(std::log10(x));
    const double p = std::pow(10.0, e);
    const double f = x / p;  // in [1, 10)
    double nf;
    if (round)
        nf = f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0;
    else
        nf = f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0;
    return nf * p;
}

AxisTicks niceTicks(double lo, double hi, int max_ticks) {
    assert(std::isfinite(lo) && std::isfinite(hi) && max_ticks >= 2);
    if (lo > hi) std::swap(lo, hi);
    if (hi - lo <= 1e-12 * std::max(std::abs(lo), std::abs(hi))) {
        const double unit = lo == 0.0 ? 1.0 : std::pow(10.0, std::floor(std::log10(std::abs(lo))));
        lo -= unit;
        hi += unit;
    }
    const double range = niceNumber(hi - lo, false);
    const double step = niceNumber(range / (max_ticks - 1), true);
    AxisTicks t;
    t.step = step;
    // A relative slack so that a bound equal to a tick up to rounding stays that tick.
    const double slack = 1e-9;
    t.lo = std::floor(lo / step + slack) * step;
    t.hi = std::ceil(hi / step - slack) * step;
    t.decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
    const long n = std::lround((t.hi - t.lo) / step);
    for (long k = 0; k <= n; ++k) {
        double v = t.lo + k * step;
        if (std::abs(v) < 1e-9 * step) v = 0.0;  // no "-0"
        t.values.push_back(v);
    }
    return t;
}

std::string formatTick(double v, int decimals) {
    char b[48];
    const double a = std::abs(v);
    if (v != 0.0 && (a >= 1e6 || a < 1e-4 || decimals > 6)) {
        std::snprintf(b, sizeof b, "%.3g", v);
    } else {
        std::snprintf(b, sizeof b, "%.*f", std::max(0, decimals), v);
    }
    return b;
}

TickLabels tickLabels(const AxisTicks& t) {
    TickLabels out;
    double big = 0.0;
    for (double v : t.values) big = std::max(big, std::abs(v));
    if (big > 0.0 && (big < 1e-3 || big >= 1e5)) out.exponent = static_cast<int>(std::floor(std::log10(big) + 1e-9));
    const double scale = std::pow(10.0, -out.exponent);
    const int decimals =
        t.step > 0.0 ? std::max(0, -static_cast<int>(std::floor(std::log10(t.step) + 1e-9)) + out.exponent) : 0;
    for (double v : t.values) {
        char b[48];
        std::snprintf(b, sizeof b, "%.*f", decimals, v * scale);
        out.text.push_back(std::string(b) == "-0" ? "0" : b);
    }
    return out;
}

std::string xmlEscape(const std::string& s) {
    std::string out;
    out.reserve(s.size());
    for (char c : s) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            case '\'':
                out += "&#39;";
                break;
            default:
                out += c;
        }
    }
    return out;
}

double PlotFrame::xPx(double x) const { return left_px + (x - this->x.lo) / (this->x.hi - this->x.lo) * width_px; }

double PlotFrame::yPx(double y) const {
    const double v = log_y ? std::log10(y) : y;
    return top_px + height_px - (v - this->y.lo) / (this->y.hi - this->y.lo) * height_px;
}

PlotFrame plotFrame(const LinePlot& plot) {
    double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
    for (const PlotSeries& s : plot.series) {
        if (s.x.size() != s.y.size())
            throw InputError("plot '" + plot.title + "': series '" + s.name + "' has " + std::to_string(s.x.size()) +
                             " x values and " + std::to_string(s.y.size()) + " y values");
        for (std::size_t k = 0; k < s.x.size(); ++k) {
            if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) continue;
            if (plot.log_y && !(s.y[k] > 0.0))
                throw InputError("plot '" + plot.title + "': a logarithmic axis needs y > 0, got " +
                                 std::to_string(s.y[k]));
            const double y = plot.log_y ? std::log10(s.y[k]) : s.y[k];
            x0 = std::min(x0, s.x[k]), x1 = std::max(x1, s.x[k]);
            y0 = std::min(y0, y), y1 = std::max(y1, y);
        }
    }
    if (!std::isfinite(x0)) throw InputError("plot '" + plot.title + "': no finite point to draw");
    PlotFrame f;
    f.log_y = plot.log_y;
    f.x = niceTicks(x0, x1, 7);
    if (plot.log_y) {
        // Whole decades.
        f.y.lo = std::floor(y0);
        f.y.hi = std::max(f.y.lo + 1.0, std::ceil(y1));
        const double span = f.y.hi - f.y.lo;
        f.y.step = std::max(1.0, std::ceil(span / 6.0));
        f.y.decimals = 0;
        for (double v = f.y.lo; v <= f.y.hi + 1e-9; v += f.y.step) f.y.values.push_back(v);
        f.y.hi = f.y.values.back();
    } else {
        f.y = niceTicks(y0, y1, 6);
    }
    f.left_px = 78.0;
    f.top_px = plot.title.empty() ? 16.0 : 34.0;
    const bool legend = plot.series.size() > 1;
    f.width_px = std::max(40.0, plot.width_px - f.left_px - 20.0);
    f.height_px = std::max(40.0, plot.height_px - f.top_px - (legend ? 72.0 : 52.0));
    return f;
}

std::string svgLinePlot(const LinePlot& plot) {
    const PlotFrame f = plotFrame(plot);
    std::ostringstream s;
    s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << plot.width_px << "\" height=\"" << plot.height_px
      << "\" viewBox=\"0 0 " << plot.width_px << ' ' << plot.height_px
      << "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n";
    s << "<rect x=\"0\" y=\"0\" width=\"" << plot.width_px << "\" height=\"" << plot.height_px
      << "\" fill=\"#ffffff\"/>\n";
    if (!plot.title.empty())
        s << "<text class=\"title\" x=\"" << fixed(plot.width_px / 2.0, 2)
          << "\" y=\"20\" text-anchor=\"middle\" font-size=\"14\" "
          << "font-weight=\"bold\">" << xmlEscape(plot.title) << "</text>\n";
    const double bottom = f.top_px + f.height_px, right = f.left_px + f.width_px;
    // Grid and ticks.
    const TickLabels xl = tickLabels(f.x);
    const TickLabels yl = f.log_y ? TickLabels{} : tickLabels(f.y);
    auto titled = [](const std::string& label, int exponent) {
        return exponent == 0 ? label : label + " (x 10^" + std::to_string(exponent) + ")";
    };
    s << "<g class=\"x-axis\" stroke=\"#000000\">\n";
    for (std::size_t k = 0; k < f.x.values.size(); ++k) {
        const double v = f.x.values[k];
        const double px = f.xPx(v);
        s << "<line x1=\"" << fixed(px, 2) << "\" y1=\"" << fixed(f.top_px, 2) << "\" x2=\"" << fixed(px, 2)
          << "\" y2=\"" << fixed(bottom, 2) << "\" stroke=\"#dddddd\"/>\n";
        s << "<line x1=\"" << fixed(px, 2) << "\" y1=\"" << fixed(bottom, 2) << "\" x2=\"" << fixed(px, 2) << "\" y2=\""
          << fixed(bottom + 5, 2) << "\"/>\n";
        s << "<text class=\"tick\" x=\"" << fixed(px, 2) << "\" y=\"" << fixed(bottom + 18, 2)
          << "\" text-anchor=\"middle\" stroke=\"none\">" << xmlEscape(xl.text[k]) << "</text>\n";
    }
    s << "</g>\n<g class=\"y-axis\" stroke=\"#000000\">\n";
    for (std::size_t k = 0; k < f.y.values.size(); ++k) {
        const double v = f.y.values[k];
        const double px = f.top_px + f.height_px - (v - f.y.lo) / (f.y.hi - f.y.lo) * f.height_px;
        s << "<line x1=\"" << fixed(f.left_px, 2) << "\" y1=\"" << fixed(px, 2) << "\" x2=\"" << fixed(right, 2)
          << "\" y2=\"" << fixed(px, 2) << "\" stroke=\"#dddddd\"/>\n";
        s << "<line x1=\"" << fixed(f.left_px - 5, 2) << "\" y1=\"" << fixed(px, 2) << "\" x2=\"" << fixed(f.left_px, 2)
          << "\" y2=\"" << fixed(px, 2) << "\"/>\n";
        const std::string label =
            f.log_y ? formatTick(std::pow(10.0, v), std::max(0, -static_cast<int>(v))) : yl.text[k];
        s << "<text class=\"tick\" x=\"" << fixed(f.left_px - 8, 2) << "\" y=\"" << fixed(px + 4, 2)
          << "\" text-anchor=\"end\" stroke=\"none\">" << xmlEscape(label) << "</text>\n";
    }
    s << "</g>\n";
    s << "<rect x=\"" << fixed(f.left_px, 2) << "\" y=\"" << fixed(f.top_px, 2) << "\" width=\"" << fixed(f.width_px, 2)
      << "\" height=\"" << fixed(f.height_px, 2) << "\" fill=\"none\" stroke=\"#000000\"/>\n";
    s << "<text class=\"x-label\" x=\"" << fixed(f.left_px + f.width_px / 2, 2) << "\" y=\"" << fixed(bottom + 36, 2)
      << "\" text-anchor=\"middle\">" << xmlEscape(titled(plot.x_label, xl.exponent)) << "</text>\n";
    s << "<text class=\"y-label\" x=\"16\" y=\"" << fixed(f.top_px + f.height_px / 2, 2) << "\" text-anchor=\"middle\" "
      << "transform=\"rotate(-90 16 " << fixed(f.top_px + f.height_px / 2, 2) << ")\">"
      << xmlEscape(titled(plot.y_label, yl.exponent)) << "</text>\n";
    // The data: one polyline per unbroken run of finite points.
    for (const PlotSeries& series : plot.series) {
        s << "<g class=\"series\" data-name=\"" << xmlEscape(series.name) << "\">\n";
        std::string points;
        auto flush = [&] {
            if (!points.empty())
                s << "<polyline fill=\"none\" stroke=\"" << xmlEscape(series.colour)
                  << "\" stroke-width=\"1.5\" points=\"" << points << "\"/>\n";
            points.clear();
        };
        for (std::size_t k = 0; k < series.x.size(); ++k) {
            if (!std::isfinite(series.x[k]) || !std::isfinite(series.y[k])) {
                flush();
                continue;
            }
            if (!points.empty()) points += ' ';
            points += fixed(f.xPx(series.x[k]), 2) + "," + fixed(f.yPx(series.y[k]), 2);
        }
        flush();
        if (series.markers)
            for (std::size_t k = 0; k < series.x.size(); ++k)
                if (std::isfinite(series.x[k]) && std::isfinite(series.y[k]))
                    s << "<circle cx=\"" << fixed(f.xPx(series.x[k]), 2) << "\" cy=\"" << fixed(f.yPx(series.y[k]), 2)
                      << "\" r=\"2.5\" fill=\"" << xmlEscape(series.colour) << "\"/>\n";
        s << "</g>\n";
    }
    if (plot.series.size() > 1) {
        double x = f.left_px;
        const double y = plot.height_px - 14.0;
        s << "<g class=\"legend\">\n";
        for (const PlotSeries& series : plot.series) {
            s << "<line x1=\"" << fixed(x, 2) << "\" y1=\"" << fixed(y - 4, 2) << "\" x2=\"" << fixed(x + 20, 2)
              << "\" y2=\"" << fixed(y - 4, 2) << "\" stroke=\"" << xmlEscape(series.colour)
              << "\" stroke-width=\"2\"/>\n";
            s << "<text x=\"" << fixed(x + 25, 2) << "\" y=\"" << fixed(y, 2) << "\">" << xmlEscape(series.name)
              << "</text>\n";
            x += 40.0 + 7.0 * static_cast<double>(series.name.size());
        }
        s << "</g>\n";
    }
    s << "</svg>\n";
    return s.str();
}

}  // namespace caustic::report
