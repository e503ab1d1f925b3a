#pragma once
// A device simulator behind the Transport interface, and a device simulator
// serving a pty.
//
// SimulatedLink runs in the sender's process on the device's own clock: a wait
// lets the device run for that long (simulated, so an hour's job takes what its
// computation takes). The handshake line is modelled byte by byte: a byte goes
// out only while the device's flowReady() is true, the exact RS-232C
// behaviour, so "never overflows" is checked exactly here.
//
// serveDevice runs a device on a terminal (a pty's master end) in real time,
// scaled: the handshake becomes XOFF / XON bytes, as a pty has no modem lines.

#include <atomic>
#include <functional>
#include <string>

#include "caustic/machine/device.h"
#include "caustic/machine/transport.h"

namespace caustic::machine {

class SimulatedLink : public Transport {
  public:
    // `bytes_per_s`: the link's speed on the device's clock (960 for 9600 8N1);
    // 0 for an instant link. `flow_control` false: a cable without handshake
    // lines, bytes go out whatever the device's flowReady() says.
    SimulatedLink(Device& device, double bytes_per_s, bool flow_control = true);

    std::size_t write(std::string_view bytes, Millis timeout) override;
    std::size_t read(char* buffer, std::size_t size, Millis timeout) override;
    bool clearToSend() override { return !closed_ && (!flow_control_ || device_.flowReady()); }
    double nowS() const override { return device_.nowS(); }
    void sleep(Millis timeout) override;
    void close() override { closed_ = true; }
    std::string name() const override { return "simulator"; }

  private:
    Device& device_;
    double byte_s_;
    bool flow_control_;
    std::string pending_;
    bool closed_ = false;
    int escape_left_ = 0;  // bytes of an escape sequence still to send past the handshake
};

struct ServeOptions {
    double time_scale = 1.0;          // device seconds per real second (100: a hundred times faster)
    std::size_t xoff_room_bytes = 0;  // send XOFF when the device's handshake drops (its own margin) ...
    long hangup_after_commands = -1;  // close the terminal after this many executed commands (a pulled cable)
    double idle_exit_s = 0.0;  // return after this long (real) with nothing received and nothing running; 0: never
    std::atomic<bool>* stop = nullptr;  // set to return
    // Called after each command the device executes (the log).
    std::function<void(const ExecutedCommand&)> on_executed;
};

enum class ServeEnd { idle, hangup, stopped, link_closed };

// Serves `device` on `link` (a TermiosTransport on a pty master, say) until
// one of ServeOptions' ends, or the link closes.
ServeEnd serveDevice(Device& device, Transport& link, const ServeOptions& options);

}  // namespace caustic::machine
