#include "stream_session.h"

#include <algorithm>
#include <cmath>

namespace caustic::machine::detail {

std::string describeCommand(const postproc::ParsedProgram& p, std::size_t k) {
    if (k >= p.program.commands.size()) return "the end of the program";
    std::string body(postproc::commandBody(p.program, k));
    if (body.size() > 40) body = body.substr(0, 40) + "...";
    return "command " + std::to_string(k + 1) + " (line " + std::to_string(p.program.commands[k].line) + ": '" + body +
           "')";
}

StreamSession::StreamSession(const postproc::ParsedProgram& p, Transport& link, const planner::Machine& m,
                             const postproc::ReadOptions& read, const StreamOptions& o)
    : p_(p), link_(link), m_(m), read_(read), o_(o), times_(commandTimes(p, m)) {
    suffix_s_.assign(times_.size() + 1, 0.0);
    for (std::size_t k = times_.size(); k-- > 0;) suffix_s_[k] = suffix_s_[k + 1] + times_[k];
}

StreamResult StreamSession::run() {
    const std::size_t n = p_.program.commands.size();
    if (o_.resume_from > n)
        throw InputError("resume: the journal says " + std::to_string(o_.resume_from) +
                         " commands are done, but the program has " + std::to_string(n));
    result_.done = o_.resume_from;
    sent_done_ = o_.resume_from;
    prepare();
    if (o_.journal && (o_.resume_from > 0 || o_.journal->reopened())) o_.journal->resumed(o_.resume_from);
    start_s_ = now();
    try {
        handshake();
        loop();
    } catch (const LinkError& e) {
        if (o_.journal) o_.journal->flush();
        throw JobError(std::string(e.what()) + "; " + confirmedText() + (o_.journal ? "; resume with --resume" : ""));
    }
    result_.elapsed_s = now() - start_s_;
    if (o_.journal) o_.journal->finished();
    return result_;
}

std::string StreamSession::confirmedText() const {
    if (unconfirmed_)
        return std::to_string(sent_done_) + " commands sent (up to " +
               describeCommand(p_, sent_done_ == 0 ? 0 : sent_done_ - 1) +
               "), none confirmed: the mill does not answer status queries";
    return std::to_string(result_.done) + " commands confirmed (up to " +
           describeCommand(p_, result_.done == 0 ? 0 : result_.done - 1) + ")";
}

void StreamSession::report(bool paused) {
    if (!o_.progress) return;
    StreamProgress pr;
    pr.done = unconfirmed_ ? sent_done_ : result_.done;
    pr.total = p_.program.commands.size();
    pr.elapsed_s = now() - start_s_;
    pr.eta_s = pr.done < suffix_s_.size() ? suffix_s_[pr.done] : 0.0;
    pr.paused = paused;
    o_.progress(pr);
}

void StreamSession::reportEvery(double& last_report_s, bool paused) {
    if (now() - last_report_s < 0.2) return;
    report(paused);
    last_report_s = now();
}

double StreamSession::allowedStallS(std::size_t from, std::size_t sent) const {
    from = std::min(from, queue_s_.size() - 1);
    const std::size_t to = std::min(std::max(sent, from + 1), queue_s_.size() - 1);
    return o_.stall_timeout_s + 1.5 * (queue_s_[to] - queue_s_[from]);
}

std::string StreamSession::stalledText(const std::string& what, double allowed_s) const {
    return "the device stalled: no " + what + " for " + general(std::round(now() - last_progress_s_)) +
           " s (the time model allows " + general(std::round(allowed_s)) + " s); " + confirmedText();
}

}  // namespace caustic::machine::detail
