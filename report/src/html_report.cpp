#include "caustic/report/html_report.h"

#include <algorithm>
#include <sstream>

#include "caustic/core/util/error.h"
#include "caustic/report/svg_plot.h"

namespace caustic::report {
namespace {

constexpr const char* kStyle = R"(
body { font-family: "DejaVu Sans", Arial, sans-serif; margin: 24px auto; max-width: 1320px; color: #222; background: #fff; }
h1 { font-size: 24px; margin-bottom: 4px; }
h2 { font-size: 19px; border-bottom: 1px solid #ccc; padding-bottom: 3px; margin-top: 32px; }
p.subtitle { color: #555; margin-top: 0; }
nav a { margin-right: 14px; }
.warning { border: 2px solid #c60; background: #fff4e5; padding: 8px 12px; margin: 8px 0; }
.ok { border: 1px solid #393; background: #effaef; padding: 8px 12px; margin: 8px 0; }
.figures { display: flex; flex-wrap: wrap; gap: 16px; align-items: flex-start; }
figure { margin: 0; max-width: 100%; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid #ccc; image-rendering: pixelated; }
figcaption { font-size: 13px; color: #444; max-width: 420px; margin-top: 4px; }
table { border-collapse: collapse; margin: 8px 0; font-size: 14px; }
th, td { border: 1px solid #bbb; padding: 3px 9px; text-align: right; }
th { background: #f0f0f0; }
td:first-child, th:first-child { text-align: left; }
tr.bad td { background: #fff0e0; }
footer { margin-top: 40px; font-size: 12px; color: #666; }
)";

// After the page has loaded: did every picture decode?
constexpr const char* kImageCheck = R"(
window.addEventListener("load", function () {
  var images = document.querySelectorAll("img");
  var failed = [];
  for (var i = 0; i < images.length; ++i) {
    var ok = images[i].complete && images[i].naturalWidth > 0;
    images[i].setAttribute("data-loaded", ok ? "yes" : "no");
    if (!ok) failed.push(images[i].getAttribute("src"));
  }
  var p = document.getElementById("image-check");
  p.textContent = failed.length === 0 ? "All " + images.length + " pictures loaded."
                                      : failed.length + " of " + images.length + " pictures did not load: " + failed.join(", ");
  p.className = failed.length === 0 ? "ok" : "warning";
  document.body.setAttribute("data-images", failed.length === 0 ? "all-loaded " + images.length : "failed " + failed.length);
});
)";

void checkSource(const std::string& src) {
    const auto fail = [&](const std::string& why) { throw InputError("report picture '" + src + "': " + why); };
    if (src.empty()) fail("empty");
    if (src.front() == '/' || src.find('\\') != std::string::npos) fail("must be a relative path");
    if (src.find(':') != std::string::npos) fail("must not name a scheme or a network");
    std::size_t start = 0;
    while (start <= src.size()) {
        const std::size_t end = std::min(src.find('/', start), src.size());
        if (src.compare(start, end - start, "..") == 0) fail("must stay in the page's directory");
        start = end + 1;
    }
}

struct BlockWriter {
    std::ostringstream& s;
    void operator()(const HtmlParagraph& p) const { s << "<p>" << xmlEscape(p.text) << "</p>\n"; }
    void operator()(const HtmlFigures& f) const {
        s << "<div class=\"figures\">\n";
        for (const HtmlImage& img : f.images) {
            checkSource(img.src);
            s << "<figure><img src=\"" << xmlEscape(img.src) << "\" alt=\"" << xmlEscape(img.caption) << "\"";
            if (img.width_px > 0) s << " width=\"" << img.width_px << "\"";
            s << "><figcaption>" << xmlEscape(img.caption) << "</figcaption></figure>\n";
        }
        s << "</div>\n";
    }
    void operator()(const HtmlTable& t) const {
        s << "<table>\n<tr>";
        for (const std::string& h : t.header) s << "<th>" << xmlEscape(h) << "</th>";
        s << "</tr>\n";
        for (const HtmlRow& row : t.rows) {
            s << (row.bad ? "<tr class=\"bad\">" : "<tr>");
            for (const std::string& cell : row.cells) s << "<td>" << xmlEscape(cell) << "</td>";
            s << "</tr>\n";
        }
        s << "</table>\n";
    }
};

}  // namespace

std::string renderHtml(const HtmlReport& r) {
    std::ostringstream s;
    s << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
    s << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
    // Nothing but this page and the pictures beside it: no network at all.
    s << "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src 'self' data:; "
         "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n";
    s << "<title>" << xmlEscape(r.title) << "</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n";
    s << "<h1>" << xmlEscape(r.title) << "</h1>\n";
    if (!r.subtitle.empty()) s << "<p class=\"subtitle\">" << xmlEscape(r.subtitle) << "</p>\n";
    s << "<nav>";
    for (const HtmlSection& sec : r.sections)
        s << "<a href=\"#" << xmlEscape(sec.id) << "\">" << xmlEscape(sec.title) << "</a>";
    s << "</nav>\n";
    s << "<section id=\"warnings\">\n";
    if (r.warnings.empty()) s << "<p class=\"ok\">No warnings.</p>\n";
    for (const std::string& w : r.warnings) s << "<p class=\"warning\">&#9888; " << xmlEscape(w) << "</p>\n";
    s << "</section>\n";
    for (const HtmlSection& sec : r.sections) {
        s << "<section id=\"" << xmlEscape(sec.id) << "\">\n<h2>" << xmlEscape(sec.title) << "</h2>\n";
        for (const HtmlBlock& b : sec.blocks) std::visit(BlockWriter{s}, b);
        s << "</section>\n";
    }
    s << "<footer><p id=\"image-check\">Pictures not checked yet (the check runs in the browser).</p>\n";
    if (!r.footer.empty()) s << "<p>" << xmlEscape(r.footer) << "</p>\n";
    s << "</footer>\n<script>" << kImageCheck << "</script>\n</body>\n</html>\n";
    return s.str();
}

std::vector<std::string> imageSources(const HtmlReport& r) {
    std::vector<std::string> out;
    for (const HtmlSection& sec : r.sections)
        for (const HtmlBlock& b : sec.blocks)
            if (const auto* f = std::get_if<HtmlFigures>(&b))
                for (const HtmlImage& img : f->images) out.push_back(img.src);
    return out;
}

}  // namespace caustic::report
