#include "caustic/planner/toolpath_io.h"

#include <charconv>
#include <fstream>
#include <sstream>
#include <string_view>
#include <vector>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/user_files.h"
#include "caustic/core/util/error.h"

namespace caustic::planner {
namespace {

void putNumber(std::string& out, double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

void checkName(const std::string& name, const char* what) {
    if (name.find_first_of("\r\n") != std::string::npos)
        throw InputError(std::string("a toolpath's ") + what + " name cannot hold a line break: " + name);
}

class LineReader {
  public:
    LineReader(const std::string& text, std::string what) : text_(text), what_(std::move(what)) {}
    bool next(std::string_view& line) {
        while (pos_ < text_.size()) {
            std::size_t end = text_.find('\n', pos_);
            if (end == std::string::npos) end = text_.size();
            line = std::string_view(text_).substr(pos_, end - pos_);
            if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
            pos_ = end + 1;
            ++number_;
            if (line.empty() || line[0] == '#') continue;
            return true;
        }
        return false;
    }
    std::string_view expect() {
        std::string_view line;
        if (!next(line)) fail("unexpected end of file");
        return line;
    }
    // "key value..." with the given key: the rest after one space.
    std::string_view keyed(std::string_view key) {
        const std::string_view line = expect();
        if (line.substr(0, key.size()) != key || (line.size() > key.size() && line[key.size()] != ' '))
            fail("expected '" + std::string(key) + "'");
        return line.size() > key.size() ? line.substr(key.size() + 1) : std::string_view();
    }
    [[noreturn]] void fail(const std::string& msg) const {
        throw InputError(what_ + ":" + std::to_string(number_) + ": " + msg);
    }
    std::vector<double> numbers(std::string_view s, std::size_t count) const {
        std::vector<double> out;
        const char* p = s.data();
        const char* end = s.data() + s.size();
        while (p < end) {
            while (p < end && *p == ' ') ++p;
            if (p == end) break;
            double v = 0.0;
            const auto r = std::from_chars(p, end, v);
            if (r.ec != std::errc() || (r.ptr < end && *r.ptr != ' ')) fail("not a number: '" + std::string(s) + "'");
            out.push_back(v);
            p = r.ptr;
        }
        if (count != std::size_t(-1) && out.size() != count)
            fail("expected " + std::to_string(count) + " numbers, got " + std::to_string(out.size()));
        return out;
    }
    double number(std::string_view key) { return numbers(keyed(key), 1)[0]; }
    // "optional value" or "key value": the rest after the key; lastKey() says which.
    std::string_view keyedOptional(std::string_view optional, std::string_view key) {
        const std::string_view line = expect();
        for (const std::string_view k : {optional, key})
            if (line.substr(0, k.size()) == k && (line.size() == k.size() || line[k.size()] == ' ')) {
                last_key_ = k;
                return line.size() > k.size() ? line.substr(k.size() + 1) : std::string_view();
            }
        fail("expected '" + std::string(key) + "'");
    }
    std::string_view lastKey() const { return last_key_; }

  private:
    const std::string& text_;
    std::string what_;
    std::size_t pos_ = 0;
    int number_ = 0;
    std::string_view last_key_;
};

}  // namespace

std::string formatToolpath(const Toolpath& path) {
    checkName(path.machine, "machine");
    checkName(path.tool, "tool");
    std::string out;
    std::size_t moves = 0;
    for (const ToolpathPass& p : path.passes) moves += p.moves.size();
    out.reserve(128 + moves * 32);
    out += "caustic-toolpath 1\n# machine frame, mm; R rapid, P plunge, C cut (planner/toolpath_io.h)\n";
    out += "machine " + path.machine + "\ntool " + path.tool + "\npark ";
    auto point = [&](const Point3& q) {
        putNumber(out, q.x_mm);
        out += ' ';
        putNumber(out, q.y_mm);
        out += ' ';
        putNumber(out, q.z_mm);
        out += '\n';
    };
    point(path.park_mm);
    for (const ToolpathPass& p : path.passes) {
        checkName(p.name, "pass");
        if (p.layer_z_mm.size() != p.layer_first_move.size())
            throw InputError("pass " + p.name + ": layer_z_mm and layer_first_move differ in size");
        checkName(p.tool, "pass tool");
        out += "pass " + p.name + '\n';
        if (!p.tool.empty()) out += "tool " + p.tool + '\n';
        out += "axis ";
        out += p.raster_axis;
        auto field = [&](const char* key, double v) {
            out += '\n';
            out += key;
            out += ' ';
            putNumber(out, v);
        };
        field("stepover_mm", p.stepover_mm);
        field("feed_mm_s", p.feed_mm_s);
        field("plunge_feed_mm_s", p.plunge_feed_mm_s);
        field("rapid_mm_s", p.rapid_mm_s);
        field("spindle_rpm", p.spindle_rpm);
        field("safe_z_mm", p.safe_z_mm);
        out += "\nlayers " + std::to_string(p.layer_z_mm.size());
        for (std::size_t k = 0; k < p.layer_z_mm.size(); ++k) {
            out += ' ';
            putNumber(out, p.layer_z_mm[k]);
            out += ' ' + std::to_string(p.layer_first_move[k]);
        }
        out += "\nmoves " + std::to_string(p.moves.size()) + '\n';
        for (const ToolpathMove& m : p.moves) {
            out += m.kind == MoveKind::Rapid ? "R " : m.kind == MoveKind::Plunge ? "P " : "C ";
            point(m.to);
        }
        out += "end\n";
    }
    return out;
}

Toolpath parseToolpath(const std::string& text, const std::string& what) {
    LineReader r(text, what);
    if (r.expect() != "caustic-toolpath 1") r.fail("not a caustic toolpath (version 1)");
    Toolpath path;
    path.machine = std::string(r.keyed("machine"));
    path.tool = std::string(r.keyed("tool"));
    const std::vector<double> park = r.numbers(r.keyed("park"), 3);
    path.park_mm = {park[0], park[1], park[2]};
    std::string_view line;
    while (r.next(line)) {
        if (line.substr(0, 5) != "pass " && line != "pass") r.fail("expected 'pass'");
        ToolpathPass p;
        p.name = line.size() > 5 ? std::string(line.substr(5)) : std::string();
        std::string_view axis = r.keyedOptional("tool", "axis");
        if (r.lastKey() == "tool") {
            p.tool = std::string(axis);
            axis = r.keyed("axis");
        }
        if (axis != "x" && axis != "y") r.fail("axis must be x or y");
        p.raster_axis = axis[0];
        p.stepover_mm = r.number("stepover_mm");
        p.feed_mm_s = r.number("feed_mm_s");
        p.plunge_feed_mm_s = r.number("plunge_feed_mm_s");
        p.rapid_mm_s = r.number("rapid_mm_s");
        p.spindle_rpm = r.number("spindle_rpm");
        p.safe_z_mm = r.number("safe_z_mm");
        const std::vector<double> layers = r.numbers(r.keyed("layers"), std::size_t(-1));
        if (layers.empty() || layers[0] < 0 || layers[0] != static_cast<double>(static_cast<std::size_t>(layers[0])) ||
            layers.size() != 1 + 2 * static_cast<std::size_t>(layers[0]))
            r.fail("layers: a count, then a level and a first move for each");
        const std::vector<double> count = r.numbers(r.keyed("moves"), 1);
        if (count[0] < 0 || count[0] != static_cast<double>(static_cast<std::size_t>(count[0])))
            r.fail("bad move count");
        const std::size_t n = static_cast<std::size_t>(count[0]);
        for (std::size_t k = 0; k < static_cast<std::size_t>(layers[0]); ++k) {
            p.layer_z_mm.push_back(layers[1 + 2 * k]);
            const double first = layers[2 + 2 * k];
            if (first < 0 || first > static_cast<double>(n) ||
                first != static_cast<double>(static_cast<std::size_t>(first)))
                r.fail("layers: a first move outside the pass");
            p.layer_first_move.push_back(static_cast<std::size_t>(first));
        }
        p.moves.reserve(n);
        for (std::size_t k = 0; k < n; ++k) {
            const std::string_view m = r.expect();
            if (m.size() < 2 || m[1] != ' ' || (m[0] != 'R' && m[0] != 'P' && m[0] != 'C'))
                r.fail("expected a move: R, P or C and three numbers");
            const std::vector<double> v = r.numbers(m.substr(2), 3);
            p.moves.push_back({m[0] == 'R'   ? MoveKind::Rapid
                               : m[0] == 'P' ? MoveKind::Plunge
                                             : MoveKind::Cut,
                               {v[0], v[1], v[2]}});
        }
        if (r.expect() != "end") r.fail("expected 'end' after " + std::to_string(n) + " moves");
        path.passes.push_back(std::move(p));
    }
    return path;
}

void writeToolpath(const std::filesystem::path& file, const Toolpath& path) {
    writeFileAtomically(file, formatToolpath(path));
}

Toolpath readToolpath(const std::filesystem::path& file) {
    return parseToolpath(readInputFile(file, "a toolpath", kMaxProgramBytes), file.string());
}

}  // namespace caustic::planner
