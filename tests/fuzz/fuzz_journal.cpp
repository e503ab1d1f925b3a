// libFuzzer target for the job journal's parser (machine/journal.h): whatever
// the bytes, parseJournal either refuses them with an InputError or returns
// counts inside the program's, and a torn last line (bytes after the last
// newline) never changes what a journal says.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "caustic/core/util/error.h"
#include "caustic/machine/journal.h"

namespace {

void require(bool ok) {
    if (!ok) std::abort();
}

bool parse(std::string_view text, caustic::machine::JournalState& out) {
    try {
        out = caustic::machine::parseJournal(text, "fuzz");
        return true;
    } catch (const caustic::InputError&) {
        return false;
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    caustic::machine::JournalState s;
    if (!parse(text, s)) return 0;
    require(s.commands <= caustic::machine::kMaxJournalCommands);
    require(s.done <= s.commands && s.sent <= s.commands && s.resumed_at <= s.commands);
    // The same up to the last newline, and with a torn line added.
    const std::string whole(text.substr(0, text.find_last_of('\n') + 1));
    caustic::machine::JournalState t;
    require(parse(whole, t));
    require(t.done == s.done && t.sent == s.sent && t.resumed_at == s.resumed_at && t.finished == s.finished &&
            t.commands == s.commands && t.program_hash == s.program_hash);
    caustic::machine::JournalState u;
    require(parse(whole + "done 1", u) && u.done == s.done);
    return 0;
}
