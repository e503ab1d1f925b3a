#pragma once
// A grbl 1.1-style G-code device. What it does, and where it simplifies grbl
// (gnea/grbl, doc/markdown/interface.md; docs/machining.md):
//  - a serial receive buffer of `rx_buffer_bytes` (128); bytes arriving with it
//    full are lost (counted in overflowBytes()). grbl's ring buffer holds one
//    byte less than its size; here it holds all of it, as senders count 128;
//  - lines leave the receive buffer one at a time, are parsed with postproc's
//    G-code reader, and go into a planner of `planner_blocks` (15) motion
//    blocks; `ok` is sent when a line is in the planner (not when it has run),
//    `error:N` when it is refused (it changes nothing). Spindle changes, dwells
//    and program ends wait for the planner to empty and are answered when done
//    (grbl synchronises them the same way);
//  - each block takes the time of the machine file's motion model (MotionClock),
//    blocks run back to back in order, and executed() lists each line when it
//    starts to run (non-motion lines take no time);
//  - real-time bytes are taken on arrival, never buffered, also with the buffer
//    full: '?' status report `<Idle|MPos:x,y,z|Bf:blocks,rx|FS:feed,rpm>`
//    (Run, Hold:0, Alarm), '!' feed hold (motion stops at once: no
//    deceleration is modelled), '~' cycle start, 0x18 soft reset (buffer,
//    planner and parser state go, the spindle stops, the banner
//    `Grbl 1.1h ['$' for help]`; a reset while moving raises ALARM:3);
//  - `ALARM:2` (soft limit) for a move outside `limits_mm` (the machine's
//    envelope in the work frame) or below `floor_z_mm` (the stock's bottom, when
//    known: our check, not grbl's); the move does not run, the buffer and
//    planner are discarded, and every line is answered `error:9` until `$X`;
//  - `$X` unlocks an alarm; other `$` commands are answered `error:3`;
//  - error codes (grbl 1.1) for what the reader can tell: 1 expected command
//    letter, 2 bad number format, 4 negative value, 9 G-code lock (alarm),
//    11 line overflow (more than `line_bytes` after blanks and comments),
//    20 unsupported command, 21 modal group violation, 22 undefined feed rate,
//    25 repeated word, 27 invalid line number, 28 value word missing,
//    31 axis words where none are used, 36 unused value words.
// The position survives resets and power cycles (the steppers stay where they
// are; grbl without homing would call it 0,0,0: we assume an operator who re-zeroes).

#include <deque>
#include <optional>
#include <string>

#include "caustic/machine/device.h"
#include "caustic/machine/motion_clock.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::machine {

struct GrblDeviceOptions {
    std::size_t rx_buffer_bytes = 128;       // serial receive buffer (bytes; grbl's RX_BUFFER_SIZE)
    std::size_t planner_blocks = 15;         // motion blocks the planner holds (grbl: 16 - 1)
    std::size_t line_bytes = 80;             // longest line after blanks and comments go (grbl's LINE_BUFFER_SIZE)
    std::optional<planner::Box3> limits_mm;  // soft limits in the program's frame; none: unchecked
    std::optional<double> floor_z_mm;        // lowest z a move may reach (the stock's bottom); none: unchecked
    DeviceFaults faults;
};

// The grbl 1.1 error code for a message of postproc's G-code reader (see above).
int grblErrorCode(const std::string& reader_message);
// What a grbl 1.1 error or alarm code means, for messages.
std::string grblErrorName(int code);
std::string grblAlarmName(int code);

class GrblDevice : public Device {
  public:
    GrblDevice(const planner::Machine& machine, GrblDeviceOptions options = {}, postproc::ReadOptions read = {});

    void receive(std::string_view bytes) override;
    std::string takeOutput() override;
    bool flowReady() const override { return true; }  // grbl has no handshake: the sender counts
    void advanceTo(double t_s) override;
    double nextEventS() const override;
    double nowS() const override { return now_s_; }

    // Power off and on: the buffer, the planner and the modal state are lost;
    // the motion stops where it is; the banner is sent.
    void powerCycle() override;

    std::size_t rxBytes() const { return rx_.size(); }
    std::size_t plannerBlocksUsed() const;
    bool alarm() const { return alarm_ != 0; }
    bool held() const { return held_; }
    bool idle() const { return queue_.empty() && !pending_ && rx_.find('\n') == std::string::npos; }
    // Where the tip is now (interpolated along a running move).
    planner::Point3 positionMm() const;
    const postproc::MachineState& parserState() const { return reader_->state(); }

  private:
    struct Block {
        std::string text;  // the line without blanks and terminator
        std::vector<postproc::CanonicalMove> moves;
        double duration_s = 0.0;
        bool ok_when_done = false;  // a synchronised line: answered when it has run
    };

    bool pump();
    bool settle();
    void work();
    void startNext();
    void status();
    bool stopAll();
    void softReset();
    void raiseAlarm(int code);
    void answer(const std::string& line);
    void takeLine(std::string line);
    void freshParser(const planner::Point3& at);

    planner::Machine machine_;
    GrblDeviceOptions options_;
    postproc::ReadOptions read_;
    std::optional<postproc::ProgramReader> reader_;
    MotionClock clock_;
    std::string rx_;
    std::string output_;
    std::deque<Block> queue_;       // accepted; front() runs when running_
    std::optional<Block> pending_;  // parsed, waiting for room in the planner (or for it to empty)
    bool running_ = false;
    double run_start_s_ = 0.0;
    double run_end_s_ = 0.0;
    std::size_t run_first_move_ = 0;  // the running block's first move in moves_
    planner::Point3 position_mm_;     // where the last finished block left the tip
    bool held_ = false;
    double held_left_s_ = 0.0;
    int alarm_ = 0;
    bool stalled_ = false;
    double now_s_ = 0.0;
    long lines_ = 0;  // lines taken from the buffer since power-on (for the faults)
    std::vector<postproc::CanonicalMove> scratch_;
};

}  // namespace caustic::machine
