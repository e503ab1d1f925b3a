#include "caustic/postproc/program.h"

namespace caustic::postproc {

const char* commandKindName(CommandKind kind) {
    switch (kind) {
        case CommandKind::Setup:
            return "setup";
        case CommandKind::Speed:
            return "speed";
        case CommandKind::Spindle:
            return "spindle";
        case CommandKind::Rapid:
            return "rapid";
        case CommandKind::Plunge:
            return "plunge";
        case CommandKind::Cut:
            return "cut";
        case CommandKind::Dwell:
            return "dwell";
        case CommandKind::Home:
            return "home";
        case CommandKind::End:
            return "end";
        case CommandKind::Comment:
            return "comment";
    }
    return "?";
}

namespace {
bool blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }
}  // namespace

std::string_view commandBody(const Program& program, std::size_t index) {
    std::string_view s = program.bytes(index);
    while (!s.empty() && blank(s.front())) s.remove_prefix(1);
    while (!s.empty() && blank(s.back())) s.remove_suffix(1);
    if (program.language == Language::Rml1 && !s.empty() && s.back() == ';') s.remove_suffix(1);
    while (!s.empty() && blank(s.back())) s.remove_suffix(1);
    return s;
}

}  // namespace caustic::postproc
