// The README's demo command (`make demo-run`, as `make demo` runs it after the
// build) on the small job, and its report rendered in headless Chromium
// (Debian's `chromium`): every picture loads, the page logs nothing to the
// console, and a screenshot of it is not blank. Skipped only when chromium is
// not installed (the Makefile's PACKAGES install it).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "caustic/core/io/image_io.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::readBytes;
using test::TempDir;
using test::writeBytes;

std::string q(const std::filesystem::path& p) { return test::quoted(p); }

std::ptrdiff_t count(const std::string& text, const std::string& what) {
    std::ptrdiff_t n = 0;
    for (std::size_t k = text.find(what); k != std::string::npos; k = text.find(what, k + what.size())) ++n;
    return n;
}

std::string chromiumPath() {
    for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
        if (std::filesystem::exists(p)) return p;
    return "";
}

int shell(const std::string& cmd) {
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Runs headless Chromium on a page with `what` (e.g. "--dump-dom" or
// "--screenshot=F --window-size=W,H"); stdout to `out`, its log to `log`.
int chromium(const std::string& binary, const TempDir& dir, const std::filesystem::path& page, const std::string& what,
             const std::filesystem::path& out, const std::filesystem::path& log) {
    const std::string cmd = binary +
                            " --headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking"
                            " --disable-extensions --allow-file-access-from-files --virtual-time-budget=10000"
                            " --enable-logging=stderr --v=0 --hide-scrollbars --user-data-dir=" +
                            q(dir / "profile") + " " + what + " " + q("file://" + page.string()) + " > " + q(out) +
                            " 2> " + q(log);
    return shell(cmd);
}

// The lines of Chromium's log that are the page's console messages.
std::vector<std::string> consoleLines(const std::string& log) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (start < log.size()) {
        const std::size_t end = std::min(log.find('\n', start), log.size());
        const std::string line = log.substr(start, end - start);
        if (line.find(":CONSOLE") != std::string::npos) out.push_back(line);
        start = end + 1;
    }
    return out;
}

TEST(ReportInChromium, TheDemoCommandOnTheSmallJobRendersEveryPictureCleanly) {
    const std::string browser = chromiumPath();
    if (browser.empty()) GTEST_SKIP() << "chromium is not installed (make deps installs it)";
    TempDir dir;
    const std::filesystem::path out = dir / "demo";

    // The README's demo command, on the small job; `demo-run` does not build.
    const std::filesystem::path make_log = dir / "make.txt";
    ASSERT_EQ(shell("make --no-print-directory -C " + q(CAUSTIC_SOURCE_DIR) + " demo-run CAUSTIC=" + q(CAUSTIC_BINARY) +
                    " DEMO_JOB=configs/jobs/small.toml DEMO_OUT=" + q(out) + " > " + q(make_log) + " 2>&1"),
              0)
        << readBytes(make_log);
    EXPECT_EQ(readBytes(make_log).find("cmake"), std::string::npos) << "demo-run must not build";
    const std::filesystem::path page = out / "index.html";
    ASSERT_TRUE(std::filesystem::exists(page));
    const std::string html = readBytes(page);
    const std::ptrdiff_t images = count(html, "<img ");
    ASSERT_GE(images, 18);

    // The control: the same harness sees a broken picture and a console error.
    writeBytes(dir / "broken.html",
               "<!DOCTYPE html><html><body><img src=\"missing.png\"><script>console.error(\"boom\");"
               "window.addEventListener('load', function () { var i = document.querySelector('img');"
               "document.body.setAttribute('data-images', i.complete && i.naturalWidth > 0 ? 'ok' : 'failed 1'); });"
               "</script></body></html>");
    ASSERT_EQ(
        chromium(browser, dir, dir / "broken.html", "--dump-dom", dir / "broken-dom.html", dir / "broken-log.txt"), 0);
    EXPECT_NE(readBytes(dir / "broken-dom.html").find("data-images=\"failed 1\""), std::string::npos);
    EXPECT_EQ(consoleLines(readBytes(dir / "broken-log.txt")).size(), 1u) << readBytes(dir / "broken-log.txt");

    // The report: the page's own check says every picture decoded.
    ASSERT_EQ(chromium(browser, dir, page, "--dump-dom", dir / "dom.html", dir / "dom-log.txt"), 0)
        << readBytes(dir / "dom-log.txt");
    const std::string dom = readBytes(dir / "dom.html");
    EXPECT_NE(dom.find("data-images=\"all-loaded " + std::to_string(images) + "\""), std::string::npos)
        << dom.substr(0, 2000);
    const std::ptrdiff_t loaded = count(dom, "data-loaded=\"yes\"");
    EXPECT_EQ(loaded, images);
    EXPECT_EQ(dom.find("data-loaded=\"no\""), std::string::npos);
    const std::vector<std::string> console = consoleLines(readBytes(dir / "dom-log.txt"));
    EXPECT_TRUE(console.empty()) << console.front();

    // A screenshot, and it is not blank: real variation, not one colour.
    const std::filesystem::path shot = dir / "shot.png";
    ASSERT_EQ(chromium(browser, dir, page, "--screenshot=" + q(shot) + " --window-size=1280,2400", dir / "shot-out.txt",
                       dir / "shot-log.txt"),
              0)
        << readBytes(dir / "shot-log.txt");
    EXPECT_TRUE(consoleLines(readBytes(dir / "shot-log.txt")).empty());
    const Image img = loadLuminance(shot);
    EXPECT_EQ(img.width, 1280);
    EXPECT_EQ(img.height, 2400);
    double mean = 0.0;
    for (float v : img.pixels) mean += v / img.pixels.size();
    double var = 0.0;
    std::size_t dark = 0;
    for (float v : img.pixels) {
        var += (v - mean) * (v - mean) / img.pixels.size();
        dark += v < 0.5f;
    }
    std::printf("screenshot: mean %.3f, sd %.3f, %.1f%% of the pixels dark\n", mean, std::sqrt(var),
                100.0 * dark / img.pixels.size());
    EXPECT_GT(std::sqrt(var), 0.1);
    EXPECT_GT(static_cast<double>(dark) / img.pixels.size(), 0.05);  // pictures and text, not a white page
}

}  // namespace
}  // namespace caustic
