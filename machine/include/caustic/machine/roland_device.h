#pragma once
// A Roland RML-1 device (EGX-600 class). What it does, and what of it is our
// assumption where Roland's documents are silent or unverified (docs/machining.md):
//  - a receive buffer of `buffer_bytes`; the handshake line drops when fewer
//    than `stop_free_bytes` are free and rises again at `resume_free_bytes`;
//    bytes arriving with the buffer full are lost and set error 16;
//  - commands (ending in ';') are executed one at a time, in order, with
//    postproc's parser; a command leaves the buffer when it starts; it takes
//    the time the machine file's motion model gives (MotionClock);
//  - escape commands are taken on arrival, never buffered: ESC.K (abort: the
//    current command finishes, the buffer is discarded, a halt is cleared),
//    ESC.E (the last error code, then cleared: 0 none, 1 a command it does not
//    understand, 13 a parameter out of range, 15 framing/parity/overrun, 16
//    buffer overflow), ESC.B (free bytes in the buffer), ESC.O (8 when the
//    buffer is empty and nothing runs, 0 otherwise: our convention; ESC.B and
//    ESC.O are documented for the EGX-300 and unverified on the EGX-600);
//    each answer is a decimal number and CR;
//  - `answers_queries = false` models a mill that only does flow control (the
//    fab modules' senders need no more): ESC.E, ESC.B and ESC.O are swallowed
//    unanswered; ESC.K (an instruction, not a query) still aborts. If a real one
//    ignored ESC.K too, a command torn by a pulled cable would meet the re-entry's
//    "PA;" and fail (a letter after its numbers) rather than run wrong: the mill
//    stops, which the sender finds as a stall;
//  - on a command error it halts (executes nothing more) until ESC.K, so that
//    the sender can tell which command failed.

#include <string>

#include "caustic/machine/device.h"
#include "caustic/machine/motion_clock.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::machine {

struct RolandDeviceOptions {
    std::size_t buffer_bytes = 2048;      // receive buffer (bytes); the EGX-600's is unverified
    std::size_t stop_free_bytes = 64;     // drop the handshake below this much room (bytes)
    std::size_t resume_free_bytes = 256;  // raise it again at this much room (bytes)
    DeviceFaults faults;
    bool answers_queries = true;  // false: queries are swallowed unanswered (a flow-control-only mill)
};

class RolandDevice : public Device {
  public:
    RolandDevice(const planner::Machine& machine, RolandDeviceOptions options = {}, postproc::ReadOptions read = {});

    void receive(std::string_view bytes) override;
    std::string takeOutput() override;
    bool flowReady() const override { return ready_; }
    void advanceTo(double t_s) override;
    double nextEventS() const override;
    double nowS() const override { return now_s_; }
    void powerCycle() override;

    std::size_t freeBytes() const { return options_.buffer_bytes - buffer_.size(); }
    bool idle() const { return !busy_ && buffer_.find(';') == std::string::npos; }
    const postproc::MachineState& state() const { return reader_.state(); }

  private:
    void escape(char letter);
    void startCommands(bool scan);
    void stripBlanks();
    void updateFlow();

    RolandDeviceOptions options_;
    postproc::ProgramReader reader_;
    MotionClock clock_;
    std::string buffer_;
    std::string output_;
    double now_s_ = 0.0;
    bool busy_ = false;
    double busy_until_s_ = 0.0;
    bool halted_ = false;
    bool stalled_ = false;
    bool ready_ = true;
    int error_ = 0;
    int escape_state_ = 0;  // 0 none, 1 after ESC, 2 after ESC '.'
    long commands_ = 0;     // started since power-on
    std::vector<postproc::CanonicalMove> scratch_;
};

}  // namespace caustic::machine
