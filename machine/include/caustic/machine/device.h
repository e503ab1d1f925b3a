#pragma once
// A simulated mill on the far end of a link: it receives bytes, answers, holds
// a flow-control line, and executes commands on its own clock. Two dialects:
// RolandDevice (RML-1, roland_device.h) and GrblDevice (grbl G-code,
// grbl_device.h). In-process behind SimulatedLink (device_link.h) for
// `--simulate` and `dry-run`; on a pty for tests of the byte path (serveDevice).

#include <cstddef>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "caustic/planner/cutter.h"
#include "caustic/planner/heightmap.h"
#include "caustic/planner/swept_face.h"
#include "caustic/postproc/canonical_move.h"

namespace caustic::machine {

// A command the device executed, in order.
struct ExecutedCommand {
    std::string text;  // its body, without terminator or blanks ("Z100,200,-50", "G1 X1 F60")
    double start_s = 0.0;
    double end_s = 0.0;
};

// Faults a test can inject.
struct DeviceFaults {
    long stall_after_commands = -1;    // after this many commands: execute and answer nothing more
    long error_at_command = -1;        // this command (0-based, counted from power-on) fails ...
    int error_code = 13;               // ... with this code (RML-1 ESC.E; grbl error:N)
    long garbage_after_commands = -1;  // after this many commands: answer queries with garbage
};

class Device {
  public:
    virtual ~Device() = default;
    // Bytes arriving on its receive line now.
    virtual void receive(std::string_view bytes) = 0;
    // What it has sent since the last call.
    virtual std::string takeOutput() = 0;
    // Its handshake output (CTS / DSR, or the XON/XOFF state): true when the
    // host may send.
    virtual bool flowReady() const = 0;
    // Runs its clock forward to t (never backward).
    virtual void advanceTo(double t_s) = 0;
    // When it next changes state without new input (+infinity when idle).
    virtual double nextEventS() const = 0;
    virtual double nowS() const = 0;
    // Power off and on: what it held (buffer, modal state, the running command) is
    // lost; the tool stays where it stopped.
    virtual void powerCycle() = 0;

    const std::vector<ExecutedCommand>& executed() const { return executed_; }
    // The moves it executed, in order (for the material removal).
    const std::vector<postproc::CanonicalMove>& moves() const { return moves_; }
    // Bytes that arrived with the receive buffer full (the host overran it).
    std::size_t overflowBytes() const { return overflow_bytes_; }
    // The largest number of bytes its receive buffer ever held.
    std::size_t peakBufferBytes() const { return peak_buffer_bytes_; }
    // Keep moves() (dry-run) or not (long streams where only the log matters).
    void keepMoves(bool keep) { keep_moves_ = keep; }

  protected:
    std::vector<ExecutedCommand> executed_;
    std::vector<postproc::CanonicalMove> moves_;
    std::size_t overflow_bytes_ = 0;
    std::size_t peak_buffer_bytes_ = 0;
    bool keep_moves_ = true;
};

// The stock after the device's moves: the planner's material removal
// (planner/removal.h) swept along what it executed, from `start`.
planner::Heightmap milledStock(const planner::Heightmap& stock, const std::vector<postproc::CanonicalMove>& moves,
                               const planner::Tool& tool);

// The as-milled face at a fine pitch from the same moves, exact along each one
// (planner/swept_face.h: straight moves between the commanded points, the tip's
// height in the machine's mechanical steps, the cone cutter), tile by tile.
planner::SweptFaceStats milledFace(const std::vector<postproc::CanonicalMove>& moves, const planner::Tool& tool,
                                   const planner::NodeGrid& grid, const planner::SweptFaceOptions& options,
                                   const planner::FaceTileSink& sink);

}  // namespace caustic::machine
