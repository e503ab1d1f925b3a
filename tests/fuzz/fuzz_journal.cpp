// libFuzzer target for what `send --resume` reads before it moves a machine:
// the program journal and the job journal (machine/journal.h) and the job
// sidecar (postproc/job_io.h), each given the same bytes. Whatever they are,
// each parser refuses them with an InputError or returns a state inside its
// own rules; a torn last line (bytes after the last newline) never changes what
// a journal says, and a sidecar read back from its own text is the same job.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "caustic/core/util/error.h"
#include "caustic/machine/journal.h"
#include "caustic/postproc/job_io.h"

namespace {

void require(bool ok) {
    if (!ok) std::abort();
}

template <class State, class Parse>
bool parse(Parse p, std::string_view text, State& out) {
    try {
        out = p(text, "fuzz");
        return true;
    } catch (const caustic::InputError&) {
        return false;
    }
}

std::string upToLastNewline(std::string_view text) { return std::string(text.substr(0, text.find_last_of('\n') + 1)); }

void programJournal(std::string_view text) {
    using caustic::machine::JournalState;
    JournalState s;
    if (!parse(caustic::machine::parseJournal, text, s)) return;
    require(s.commands <= caustic::machine::kMaxJournalCommands);
    require(s.done <= s.commands && s.sent <= s.commands && s.resumed_at <= s.commands);
    // The same up to the last newline, and with a torn line added.
    const std::string whole = upToLastNewline(text);
    JournalState t;
    require(parse(caustic::machine::parseJournal, whole, t));
    require(t.done == s.done && t.sent == s.sent && t.resumed_at == s.resumed_at && t.finished == s.finished &&
            t.commands == s.commands && t.program_hash == s.program_hash);
    JournalState u;
    require(parse(caustic::machine::parseJournal, whole + "done 1", u) && u.done == s.done);
}

void jobJournal(std::string_view text) {
    using caustic::machine::JobJournalState;
    JobJournalState s;
    if (!parse(caustic::machine::parseJobJournal, text, s)) return;
    // Programs in order: finished only after confirmed, confirmed only after the one before finished.
    require(s.finished <= s.confirmed && s.confirmed <= s.finished + 1 && s.confirmed <= s.programs);
    const std::string whole = upToLastNewline(text);
    JobJournalState t;
    require(parse(caustic::machine::parseJobJournal, whole, t));
    require(t.job_hash == s.job_hash && t.programs == s.programs && t.confirmed == s.confirmed &&
            t.finished == s.finished);
    JobJournalState u;
    require(parse(caustic::machine::parseJobJournal, whole + "finished 1", u) && u.finished == s.finished &&
            u.confirmed == s.confirmed);
}

void jobSidecar(std::string_view text) {
    using caustic::postproc::Job;
    Job job;
    if (!parse(caustic::postproc::parseJobFile, text, job)) return;
    require(job.programs.size() >= 2);
    Job back;
    require(parse(caustic::postproc::parseJobFile, caustic::postproc::jobFileText(job), back));
    require(back.language == job.language && back.machine == job.machine &&
            back.touch_off_mm.x_mm == job.touch_off_mm.x_mm && back.touch_off_mm.y_mm == job.touch_off_mm.y_mm &&
            back.touch_off_mm.z_mm == job.touch_off_mm.z_mm && back.estimated_s == job.estimated_s &&
            back.programs.size() == job.programs.size());
    for (std::size_t k = 0; k < job.programs.size(); ++k) {
        const caustic::postproc::JobProgram &a = job.programs[k], &b = back.programs[k];
        require(a.file == b.file && a.tool == b.tool && a.passes == b.passes && a.bytes == b.bytes &&
                a.estimated_s == b.estimated_s);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    programJournal(text);
    jobJournal(text);
    jobSidecar(text);
    return 0;
}
