#pragma once
// The link to a mill: bytes out, bytes in, and whether the device lets us send.
// Three kinds sit behind this interface: a real serial port (libserialport), a
// pseudo-terminal or a tty opened by path (termios), and a device simulator in
// the same process (SimulatedLink, device_link.h).

#include <chrono>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

namespace caustic::machine {

using Millis = std::chrono::milliseconds;

// The link failed while in use: the cable was pulled, the pty's other end
// closed, an I/O error. (Opening a port that is missing, busy or forbidden is
// bad input: caustic::InputError.)
class LinkError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

enum class FlowControl {
    none,     // nothing: the sender must count (grbl) or never outrun the device
    rtscts,   // hardware: the device drops CTS when its buffer is full
    dtrdsr,   // hardware: the device drops DSR (Roland's MDX-20/40 and fab modules' default)
    xonxoff,  // software: the device sends XOFF (0x13) and XON (0x11)
};

enum class Parity { none, odd, even, mark, space };

// RS-232C settings. Roland's engravers default to 9600 8N1 with hardware
// handshaking (EGX-600 manual); grbl to 115200 8N1 without.
struct SerialSettings {
    int baud = 9600;    // bits per second
    int data_bits = 8;  // 5..8
    Parity parity = Parity::none;
    int stop_bits = 1;  // 1 or 2
    FlowControl flow = FlowControl::rtscts;
};

// Names as the command line spells them ("rtscts", "odd"); parse* throw
// InputError naming `flag` and the value.
std::string toString(FlowControl flow);
std::string toString(Parity parity);
FlowControl parseFlowControl(const std::string& text, const std::string& flag = "--flow");
Parity parseParity(const std::string& text, const std::string& flag = "--parity");
// Throws InputError for a baud rate <= 0, data bits outside 5..8, stop bits other than 1 or 2.
void checkSettings(const SerialSettings& settings);

// The software flow-control bytes.
inline constexpr char kXon = 0x11;
inline constexpr char kXoff = 0x13;

class Transport {
  public:
    virtual ~Transport() = default;
    Transport() = default;
    Transport(const Transport&) = delete;
    Transport& operator=(const Transport&) = delete;

    // Writes a prefix of `bytes`, waiting at most `timeout` while the link or
    // the device's flow control holds us back; returns how many bytes went out
    // (0 on a timeout). Throws LinkError if the link is gone.
    virtual std::size_t write(std::string_view bytes, Millis timeout) = 0;
    // Reads what has arrived, waiting at most `timeout` for the first byte;
    // returns the count (0 on a timeout). XON/XOFF bytes are taken out of the
    // stream when the flow control is xonxoff. Throws LinkError if the link is gone.
    virtual std::size_t read(char* buffer, std::size_t size, Millis timeout) = 0;
    // Whether the device lets us send now: CTS or DSR raised, or no XOFF
    // outstanding; always true without flow control.
    virtual bool clearToSend() = 0;
    // Bytes written but still queued by the operating system, not yet on the
    // wire (TIOCOUTQ); 0 where it cannot tell (a pty, the simulator).
    virtual std::size_t queuedBytes() { return 0; }
    // The link's clock in seconds: the steady clock for real links, the
    // device's simulated time for a simulated one. Timeouts and ETAs use it.
    virtual double nowS() const = 0;
    // Waits `timeout` on the link's clock without reading (a simulated link lets its device run).
    virtual void sleep(Millis timeout) = 0;
    virtual void close() = 0;
    // The port's name for messages ("/dev/ttyUSB0", "simulator").
    virtual std::string name() const = 0;
};

// Opens a port by path: through libserialport when it knows the port (a real
// UART or USB adapter), otherwise through termios when the path is a terminal
// (a pseudo-terminal: libserialport 0.1.1 will not open those). Throws
// InputError for a missing port, one without permission, a busy one, a path
// that is not a terminal, or settings the port cannot take (RTS/CTS on a pty).
std::unique_ptr<Transport> openTransport(const std::string& path, const SerialSettings& settings);

}  // namespace caustic::machine
