#include "caustic/postproc/program_reader.h"

#include <fstream>
#include <sstream>

#include "caustic/core/io/user_files.h"
#include "caustic/core/util/error.h"
#include "reader_support.h"

namespace caustic::postproc {

std::string ParseError::describe() const {
    return "line " + std::to_string(at.line) + ", column " + std::to_string(at.column) + ": " + message;
}

std::size_t commandEnd(Language language, std::string_view bytes) {
    const char terminator = language == Language::Rml1 ? ';' : '\n';
    const std::size_t k = bytes.find(terminator);
    return k == std::string_view::npos ? k : k + 1;
}

ProgramReader::ProgramReader(Language language, ReadOptions options) : language_(language), options_(options) {
    state_.position_mm = options_.start_mm;
}

ReadCommand ProgramReader::execute(std::string_view command, std::vector<CanonicalMove>& moves, SourceLocation at) {
    const std::size_t moves_before = moves.size();
    const MachineState before = state_;
    ReadCommand r = language_ == Language::Rml1 ? executeRml1(command, moves, at) : executeGcode(command, moves, at);
    r.command.length = static_cast<std::uint32_t>(command.size());
    r.command.offset = at.offset;
    if (!r.ok) {  // a bad command changes nothing
        moves.resize(moves_before);
        state_ = before;
        r.move_count = 0;
    }
    r.first_move = moves_before;
    r.move_count = moves.size() - moves_before;
    ++commands_;
    return r;
}

namespace detail {

SourceLocation advance(SourceLocation at, std::string_view bytes, std::size_t k) {
    for (std::size_t i = 0; i < k && i < bytes.size(); ++i) {
        ++at.offset;
        if (bytes[i] == '\n') {
            ++at.line;
            at.column = 1;
        } else {
            ++at.column;
        }
    }
    return at;
}

std::string byteName(unsigned char c) {
    static const char* hex = "0123456789ABCDEF";
    std::string s = "0x";
    s += hex[c >> 4];
    s += hex[c & 15];
    return s;
}

// The first byte that has no business in a program: not printable ASCII and not
// a blank. Returns its index or npos.
std::size_t firstBadByte(std::string_view s) {
    for (std::size_t i = 0; i < s.size(); ++i) {
        const auto c = static_cast<unsigned char>(s[i]);
        if (c == '\t' || c == '\r' || c == '\n') continue;
        if (c < 0x20 || c >= 0x7f) return i;
    }
    return std::string_view::npos;
}

}  // namespace detail

ParsedProgram parseProgram(Language language, std::string_view bytes, const ReadOptions& options) {
    ParsedProgram out;
    out.program.language = language;
    out.program.text.assign(bytes);
    out.program.commands.reserve(bytes.size() / 16 + 16);
    out.moves.reserve(bytes.size() / 16 + 16);
    ProgramReader reader(language, options);
    const char terminator = language == Language::Rml1 ? ';' : '\n';
    SourceLocation at;  // of `pos`
    std::size_t pos = 0;
    while (pos < bytes.size()) {
        std::size_t end = bytes.find(terminator, pos);
        bool truncated = false;
        if (end == std::string_view::npos) {
            // What is left: blanks belong to the previous command; anything else
            // is a last G-code line without its newline, or a truncated RML-1 command.
            const std::string_view rest = bytes.substr(pos);
            if (rest.find_first_not_of(" \t\r\n") == std::string_view::npos) {
                if (!out.program.commands.empty())
                    out.program.commands.back().length += static_cast<std::uint32_t>(rest.size());
                else
                    out.program.commands.push_back(
                        {0, static_cast<std::uint32_t>(rest.size()), 1, CommandKind::Comment, -1, true});
                break;
            }
            end = bytes.size();
            truncated = language == Language::Rml1;
        } else {
            ++end;
            if (language == Language::Rml1)  // the line ending after ';' goes with it
                while (end < bytes.size() && (bytes[end] == '\r' || bytes[end] == '\n')) ++end;
        }
        std::string_view text = bytes.substr(pos, end - pos);
        std::vector<CanonicalMove>& moves = out.moves;
        ReadCommand r;
        if (text.size() > options.max_command_bytes) {
            r.ok = false;
            r.command.offset = at.offset;
            r.command.length = static_cast<std::uint32_t>(text.size());
            r.error = {at, "command longer than " + std::to_string(options.max_command_bytes) + " bytes"};
            r.at = at;
        } else if (truncated) {  // RML-1 bytes after the last ';'
            const std::size_t k = text.find_first_not_of(" \t\r\n");
            r.ok = false;
            r.at = detail::advance(at, text, k);
            r.command.offset = at.offset;
            r.command.length = static_cast<std::uint32_t>(text.size());
            r.error = {r.at, "truncated: the last command has no ';'"};
        } else {
            r = reader.execute(text, moves, at);
        }
        r.command.line = r.at.line;
        for (std::size_t k = r.first_move; k < r.first_move + r.move_count; ++k)
            moves[k].command = out.program.commands.size();
        if (r.ok && r.command.kind == CommandKind::Dwell)
            out.dwells.emplace_back(out.program.commands.size(), r.dwell_s);
        out.program.commands.push_back(r.command);
        if (!r.ok && out.errors.size() < options.max_errors) out.errors.push_back(r.error);
        at = detail::advance(at, text, text.size());
        pos = end;
    }
    out.final_state = reader.state();
    return out;
}

Language languageOfFile(const std::filesystem::path& path) {
    std::string ext = path.extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".rml" || ext == ".prn" || ext == ".rol") return Language::Rml1;
    if (ext == ".nc" || ext == ".gcode" || ext == ".ngc" || ext == ".tap") return Language::Gcode;
    throw InputError(path.string() + ": unknown program type '" + ext +
                     "' (expected .rml for RML-1 or .nc for G-code, or give --format)");
}

ParsedProgram readProgramFile(const std::filesystem::path& path, Language language, const ReadOptions& options) {
    const std::string text = readInputFile(path, "a program", kMaxProgramBytes);
    ParsedProgram parsed = parseProgram(language, text, options);
    if (!parsed.errors.empty()) throw InputError(path.string() + ": " + parsed.errors.front().describe());
    return parsed;
}

}  // namespace caustic::postproc
