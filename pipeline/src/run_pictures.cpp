#include "run_pictures.h"

#include <fmt/format.h>

#include <cmath>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/image_io.h"
#include "caustic/report/surface_pictures.h"
#include "caustic/report/svg_plot.h"

namespace caustic::pipeline {
namespace {

report::LinePlot linePlot(std::string title, std::string x_label, std::string y_label) {
    report::LinePlot p;
    p.title = std::move(title);
    p.x_label = std::move(x_label);
    p.y_label = std::move(y_label);
    return p;
}

std::string annealPlot(const AnnealResult& anneal) {
    report::LinePlot p = linePlot("Annealing: energy per sweep", "sweep", "energy E = (C + S) / m^2");
    report::PlotSeries s{"E", {}, {}};
    for (std::size_t k = 0; k < anneal.energy.size(); ++k) {
        s.x.push_back(static_cast<double>(k));
        s.y.push_back(anneal.energy[k]);
    }
    p.series.push_back(s);
    return report::svgLinePlot(p);
}

std::string emPlot(const Decomposition& d) {
    report::LinePlot p = linePlot("EM: log-likelihood per iteration", "iteration", "mean ln f (f in mm^-2)");
    report::PlotSeries s;
    s.name = "log-likelihood";
    s.markers = d.em.size() <= 60;
    for (std::size_t k = 0; k < d.em.size(); ++k) {
        s.x.push_back(static_cast<double>(k));
        s.y.push_back(d.em[k].log_likelihood);
    }
    p.series.push_back(s);
    return report::svgLinePlot(p);
}

std::string focusPlot(const std::vector<FocusPoint>& focus) {
    report::LinePlot p = linePlot("Focus: caustic against the target", "distance / D", "SSIM, PSNR / 30 dB");
    report::PlotSeries ssim, psnr;
    ssim.name = "SSIM";
    ssim.markers = true;
    psnr.name = "PSNR / 30 dB";
    psnr.colour = "#d62728";
    psnr.markers = true;
    for (const FocusPoint& f : focus) {
        ssim.x.push_back(f.factor), ssim.y.push_back(f.vs_target.ssim);
        psnr.x.push_back(f.factor);
        psnr.y.push_back(std::isfinite(f.vs_target.psnr_db) ? f.vs_target.psnr_db / 30.0 : std::nan(""));
    }
    p.series = {ssim, psnr};
    return report::svgLinePlot(p);
}

std::string tomlString(const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
    }
    return out + "\"";
}

}  // namespace

void writeRunPictures(const std::filesystem::path& dir, const RunOutcome& o) {
    const std::filesystem::path rep = dir / "report";
    const Surface& surface = o.design.assembly.surface;
    const Image& target = o.design.target.image;
    writePngGrey8(rep / "target.png", viewerFromWall(encodeForDisplay(target, maxValue(target)), surface.reflective));
    writePngGrey8(rep / "relief.png", report::shadedRelief(surface));
    writePngGrey8(rep / "milled-relief.png", report::shadedRelief(o.milled));
    const double lo = o.thickness_min_mm, hi = o.thickness_max_mm > lo ? o.thickness_max_mm : lo + 1.0;
    writePngRgb8(rep / "heightmap.png", report::heightMapPicture(surface, lo, hi));
    writeFileAtomically(rep / "heightmap-scale.svg", report::svgColourBar(lo, hi, "glass thickness T (mm)", 400));
    writeFileAtomically(rep / "anneal.svg", annealPlot(o.design.assembly.anneal));
    writeFileAtomically(rep / "em.svg", emPlot(o.design.decomposition));
    writeFileAtomically(rep / "focus.svg", focusPlot(o.focus));
}

std::string stockToml(const planner::Stock& s, const std::string& why) {
    return fmt::format(
        "# The block `caustic run` milled this lens from. {}\n\n[stock]\nname = {}\nmaterial = \"PMMA\"             # "
        "for "
        "people\nsize_x_mm = {}             # extent along the machine's X (mm)\nsize_y_mm = {}             # extent "
        "along the machine's Y (mm)\nthickness_mm = {}          # table to top face (mm)\ntable_x_mm = {}            # "
        "the stock's lower-left corner on the table, machine X (mm)\ntable_y_mm = {}            # the stock's "
        "lower-left corner on the table, machine Y (mm)\ntable_z_mm = {}            # the stock's bottom above the "
        "lowest tip position (mm)\n",
        why, tomlString(s.name), s.size_x_mm, s.size_y_mm, s.thickness_mm, s.table_x_mm, s.table_y_mm, s.table_z_mm);
}

}  // namespace caustic::pipeline
