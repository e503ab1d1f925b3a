#include "caustic/pipeline/config/toml_reader.h"

#include <string_view>
#include <vector>

#include "caustic/core/io/user_files.h"

namespace caustic::pipeline {
namespace {

// Past a string, from its opening quote; returns the index after it.
std::size_t skipString(std::string_view t, std::size_t i) {
    const char q = t[i];
    const bool triple = t.substr(i, 3) == std::string(3, q);
    i += triple ? 3 : 1;
    while (i < t.size()) {
        if (q == '"' && t[i] == '\\') {
            i += 2;
            continue;
        }
        if (!triple && t[i] == '\n') return i;  // unterminated: the parser says so
        if (t[i] == q && (!triple || t.substr(i, 3) == std::string(3, q))) return i + (triple ? 3 : 1);
        ++i;
    }
    return i;
}

}  // namespace

int tomlNestingDepth(std::string_view t) {
    // The table a key lands in is [header] segments + its dotted segments deep,
    // and each inline table or array opened in a value one deeper.
    struct Open {
        char kind;  // '[' array, '{' inline table
        int depth;  // of the values inside
    };
    std::vector<Open> open;
    int header = 0, segments = 1, deepest = 0, pair = 0;
    bool value = false, in_header = false, array_header = false;
    auto base = [&] { return open.empty() ? header : open.back().depth; };
    for (std::size_t i = 0; i < t.size();) {
        const char c = t[i];
        if (c == '"' || c == '\'') {
            i = skipString(t, i);
            continue;
        }
        if (c == '#') {
            while (i < t.size() && t[i] != '\n') ++i;
            continue;
        }
        ++i;
        const bool key = !value && !in_header && (open.empty() || open.back().kind == '{');
        if (in_header) {
            if (c == '.') ++segments;
            if (c == ']') {
                header = segments + array_header;  // [[a]]: the array a, then a table in it
                deepest = std::max(deepest, header);
                in_header = false;
                if (i < t.size() && t[i] == ']') ++i;  // [[array of tables]]
            }
        } else if (c == '\n' && open.empty()) {
            value = false;
            segments = 1;
        } else if (c == '[' && open.empty() && !value) {
            in_header = true;
            segments = 1;
            array_header = i < t.size() && t[i] == '[';
            if (array_header) ++i;
        } else if (key && c == '.') {
            ++segments;
        } else if (key && c == '=') {
            pair = base() + segments;
            deepest = std::max(deepest, pair);
            value = true;
            segments = 1;
        } else if (value && (c == '[' || c == '{')) {
            const int inside = (open.empty() || open.back().kind == '{') ? pair : open.back().depth + 1;
            open.push_back({c, inside});
            deepest = std::max(deepest, inside + 1);
            value = c == '[';
        } else if ((c == ']' || c == '}') && !open.empty()) {
            open.pop_back();
            value = true;
            if (!open.empty() && open.back().kind == '{') pair = open.back().depth;
        } else if (c == ',' && !open.empty()) {
            value = open.back().kind == '[';
        }
    }
    return deepest;
}

toml::table parseTomlFile(const std::filesystem::path& path) {
    const std::string file = path.string();
    const std::string text = readInputFile(path, "a TOML file", kMaxConfigBytes);
    // toml++ recurses over nested tables (a header [a.a.a...] of 10^5 keys
    // overflows the stack); our files are a few levels deep.
    if (const int depth = tomlNestingDepth(text); depth > kMaxTomlDepth)
        throw InputError(file + ": tables nested " + std::to_string(depth) + " deep, more than the " +
                         std::to_string(kMaxTomlDepth) + " allowed");
    try {
        return toml::parse(text, file);
    } catch (const toml::parse_error& e) {
        const auto& where = e.source().begin;
        throw InputError(file + ":" + std::to_string(where.line) + ":" + std::to_string(where.column) + ": " +
                         std::string(e.description()));
    }
}

void checkTables(const toml::table& root, const std::string& file, const std::set<std::string>& tables) {
    for (const auto& [key, value] : root) {
        if (!tables.count(std::string(key.str())))
            throw InputError(file + ": unknown table [" + std::string(key.str()) + "]");
        if (!value.is_table()) throw InputError(file + ": " + std::string(key.str()) + " must be a table");
    }
}

void TableReader::rejectUnknown() const {
    if (!table_) return;
    for (const auto& [key, value] : *table_)
        if (!known_.count(std::string(key.str())))
            throw InputError(file_ + ": unknown key " + name_ + "." + std::string(key.str()));
}

}  // namespace caustic::pipeline
