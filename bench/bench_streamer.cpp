// The streamer through a pseudo-terminal, printed as Markdown for bench/RESULTS.md.
//
//   bench_streamer [--mb M]
//
// 1. Throughput: the whole stack (RML-1 streamer, termios transport with
//    XON/XOFF, a pty, a Roland device simulator served on the master end in
//    another thread, executing instantly, with a 1 MB buffer) moving an M MB
//    program (default 8) of `Z x,y,z;` moves. The goal: at least ten times the
//    byte rate of 115200 baud 8N1 (11520 B/s), i.e. 115200 B/s.
// 2. Waiting: the same device told to stall after 20 commands; the streamer
//    waits for its reply timeout (5 s). CPU time of the streaming thread
//    (getrusage RUSAGE_THREAD) over the wall time of the wait: no busy-wait.
// 3. grbl: the G-code streamer against a grbl device simulator (128-byte
//    receive buffer, 15-block planner, executing instantly) through a pty
//    without flow control, in char-count and send-response modes, a G MB
//    program (--grbl-mb, default 2) of `G1 X Y Z` lines; and the wait on a
//    stalled grbl device.
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include "caustic/machine/device_link.h"
#include "caustic/machine/grbl_device.h"
#include "caustic/machine/roland_device.h"
#include "caustic/machine/streamer.h"
#include "caustic/machine/termios_transport.h"

using namespace caustic;
using namespace caustic::machine;

namespace {

double threadCpuS() {
    rusage u{};
    getrusage(RUSAGE_THREAD, &u);
    return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::string program(double mb) {
    std::string s = ";;^IN;\n!MC0;\nPA;\nV50.0;\nZ1000,1000,500;\nV5.0;\n";
    long k = 0;
    while (s.size() < mb * 1e6) {
        char b[64];
        std::snprintf(b, sizeof b, "Z%ld,%ld,%ld;\n", 1000 + (k % 4000), 1000 + (k / 4000) % 4000, -50 - (k % 7));
        s += b;
        ++k;
    }
    s += "!MC0;\nZ0,0,500;\n";
    return s;
}

std::string gcodeProgram(double mb) {
    std::string s = "G21 G90 G94\nG0 Z5\nG0 X10 Y10\nS20000 M3\nG1 Z-0.5 F300\n";
    long k = 0;
    while (s.size() < mb * 1e6) {
        char b[64];
        std::snprintf(b, sizeof b, "G1 X%.2f Y%.2f Z%.2f\n", 10.0 + 0.01 * (k % 4000),
                      10.0 + 0.01 * ((k / 4000) % 4000), -0.5 - 0.01 * (k % 7));
        s += b;
        ++k;
    }
    s += "G0 Z5\nM5\nM2\n";
    return s;
}

template <class D, class O>
struct Served {
    PseudoTerminal pty;
    D device;
    std::atomic<bool> stop{false};
    std::thread thread;
    Served(const planner::Machine& m, O o) : pty(openPseudoTerminal()), device(m, o) {
        device.keepMoves(false);
        thread = std::thread([this] {
            TermiosTransport link(pty.master_fd, pty.slave_path, FlowControl::none);
            ServeOptions s;
            s.time_scale = 1e9;  // instant: the device is never the bottleneck here
            s.stop = &stop;
            serveDevice(device, link, s);
        });
    }
    ~Served() {
        stop = true;
        thread.join();
        ::close(pty.slave_fd);
    }
};

}  // namespace

int main(int argc, char** argv) {
    double mb = 8.0, grbl_mb = 2.0;
    for (int k = 1; k + 1 < argc; ++k) {
        if (std::strcmp(argv[k], "--mb") == 0) mb = std::atof(argv[k + 1]);
        if (std::strcmp(argv[k], "--grbl-mb") == 0) grbl_mb = std::atof(argv[k + 1]);
    }
    const planner::Machine m;
    postproc::ReadOptions read;
    read.machine = m;
    const std::string text = program(mb);
    const postproc::ParsedProgram p = postproc::parseProgram(postproc::Language::Rml1, text, read);
    if (!p.errors.empty()) {
        std::fprintf(stderr, "bad program: %s\n", p.errors.front().describe().c_str());
        return 1;
    }
    std::printf(
        "| what | bytes | commands | wall (s) | rate (B/s) | x 115200 baud | streamer CPU (s) "
        "|\n|---|---|---|---|---|---|---|\n");
    {
        RolandDeviceOptions o;
        o.buffer_bytes = 1 << 20;
        o.stop_free_bytes = (1 << 20) - (64 << 10);  // XOFF at 64 KB filled: room for the pty's in-flight bytes
        o.resume_free_bytes = (1 << 20) - (32 << 10);
        Served<RolandDevice, RolandDeviceOptions> served(m, o);
        SerialSettings s;
        s.flow = FlowControl::xonxoff;
        s.baud = 115200;
        TermiosTransport link(served.pty.slave_path, s);
        StreamOptions so;
        so.poll_interval_s = 0.25;
        // From the first progress report: the per-command time model is computed before it (setup).
        double c0 = 0.0;
        auto t0 = std::chrono::steady_clock::now();
        const auto setup0 = t0;
        bool started = false;
        so.progress = [&](const StreamProgress&) {
            if (started) return;
            started = true;
            c0 = threadCpuS();
            t0 = std::chrono::steady_clock::now();
        };
        const StreamResult r = streamProgram(p, link, m, read, so);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double cpu = threadCpuS() - c0;
        std::fprintf(stderr, "setup (time model of %zu commands): %.2f s\n", p.program.commands.size(),
                     std::chrono::duration<double>(t0 - setup0).count());
        std::printf("| stream through a pty, XON/XOFF | %zu | %zu | %.2f | %.0f | %.1f | %.2f |\n", r.bytes_sent,
                    r.done, wall, r.bytes_sent / wall, r.bytes_sent / wall / 11520.0, cpu);
        if (served.device.overflowBytes() != 0) std::printf("OVERFLOW %zu bytes\n", served.device.overflowBytes());
    }
    {
        RolandDeviceOptions o;
        o.faults.stall_after_commands = 20;
        Served<RolandDevice, RolandDeviceOptions> served(m, o);
        SerialSettings s;
        s.flow = FlowControl::xonxoff;
        TermiosTransport link(served.pty.slave_path, s);
        StreamOptions so;
        so.reply_timeout_s = 5.0;
        double c0 = 0.0;
        auto t0 = std::chrono::steady_clock::now();
        bool started = false;
        so.progress = [&](const StreamProgress&) {
            if (started) return;
            started = true;
            c0 = threadCpuS();
            t0 = std::chrono::steady_clock::now();
        };
        std::string msg;
        try {
            streamProgram(p, link, m, read, so);
        } catch (const JobError& e) {
            msg = e.what();
        }
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double cpu = threadCpuS() - c0;
        std::printf("| wait for a stalled device (5 s reply timeout) | | | %.2f | | | %.3f (%.2f %% of one core) |\n",
                    wall, cpu, 100.0 * cpu / wall);
        std::fprintf(stderr, "stall: %s\n", msg.c_str());
    }
    // grbl.
    const std::string gtext = gcodeProgram(grbl_mb);
    const postproc::ParsedProgram g = postproc::parseProgram(postproc::Language::Gcode, gtext, read);
    if (!g.errors.empty()) {
        std::fprintf(stderr, "bad G-code program: %s\n", g.errors.front().describe().c_str());
        return 1;
    }
    for (GrblMode mode : {GrblMode::char_count, GrblMode::send_response}) {
        Served<GrblDevice, GrblDeviceOptions> served(m, GrblDeviceOptions{});
        SerialSettings s;
        s.flow = FlowControl::none;
        s.baud = 115200;
        TermiosTransport link(served.pty.slave_path, s);
        StreamOptions so;
        so.grbl_mode = mode;
        double c0 = 0.0;
        auto t0 = std::chrono::steady_clock::now();
        bool started = false;
        so.progress = [&](const StreamProgress&) {
            if (started) return;
            started = true;
            c0 = threadCpuS();
            t0 = std::chrono::steady_clock::now();
        };
        const StreamResult r = streamProgram(g, link, m, read, so);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double cpu = threadCpuS() - c0;
        std::printf("| grbl %s through a pty (128-byte buffer) | %zu | %zu | %.2f | %.0f | %.1f | %.2f |\n",
                    toString(mode).c_str(), r.bytes_sent, r.done, wall, r.bytes_sent / wall,
                    r.bytes_sent / wall / 11520.0, cpu);
        std::fprintf(stderr, "grbl %s: peak buffer %zu bytes, overflow %zu\n", toString(mode).c_str(),
                     served.device.peakBufferBytes(), served.device.overflowBytes());
        if (served.device.overflowBytes() != 0) std::printf("OVERFLOW %zu bytes\n", served.device.overflowBytes());
    }
    {
        GrblDeviceOptions o;
        o.faults.stall_after_commands = 20;
        Served<GrblDevice, GrblDeviceOptions> served(m, o);
        SerialSettings s;
        s.flow = FlowControl::none;
        s.baud = 115200;
        TermiosTransport link(served.pty.slave_path, s);
        StreamOptions so;
        so.reply_timeout_s = 5.0;
        double c0 = 0.0;
        auto t0 = std::chrono::steady_clock::now();
        bool started = false;
        so.progress = [&](const StreamProgress&) {
            if (started) return;
            started = true;
            c0 = threadCpuS();
            t0 = std::chrono::steady_clock::now();
        };
        std::string msg;
        try {
            streamProgram(g, link, m, read, so);
        } catch (const JobError& e) {
            msg = e.what();
        }
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double cpu = threadCpuS() - c0;
        std::printf(
            "| grbl: wait for a stalled device (5 s reply timeout) | | | %.2f | | | %.3f (%.2f %% of one core) |\n",
            wall, cpu, 100.0 * cpu / wall);
        std::fprintf(stderr, "grbl stall: %s\n", msg.c_str());
    }
    return 0;
}
