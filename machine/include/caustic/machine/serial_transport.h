#pragma once
// A real serial port through libserialport: UARTs, USB adapters, Bluetooth.
// (It will not open a pseudo-terminal; TermiosTransport does those.)

#include <optional>
#include <string>
#include <vector>

#include "caustic/machine/transport.h"

struct sp_port;

namespace caustic::machine {

// What libserialport tells about a port.
struct PortInfo {
    std::string name;         // "/dev/ttyUSB0"
    std::string description;  // "FT232R USB UART - A600XYZ"
    std::string transport;    // "native", "usb", "bluetooth"
    int usb_vid = -1;         // USB vendor and product id, -1 when not USB
    int usb_pid = -1;
    std::string manufacturer;  // USB strings, empty when not USB
    std::string product;
    std::string serial;
};

// Every port the system has. Throws std::runtime_error if enumeration fails.
std::vector<PortInfo> listSerialPorts();

// Whether libserialport knows `path` as a port (it does not know ptys).
bool isSerialPort(const std::string& path);

class SerialTransport : public Transport {
  public:
    // Opens the port and applies `settings`. Throws InputError for a missing
    // port, no permission, a busy port, or settings the port refuses.
    SerialTransport(const std::string& path, const SerialSettings& settings);
    ~SerialTransport() override;

    std::size_t write(std::string_view bytes, Millis timeout) override;
    std::size_t read(char* buffer, std::size_t size, Millis timeout) override;
    bool clearToSend() override;
    std::size_t queuedBytes() override;
    double nowS() const override;
    void sleep(Millis timeout) override;
    void close() override;
    std::string name() const override { return name_; }

    // The settings the port reports back after opening (tests, `caustic ports`).
    SerialSettings settings() const;

  private:
    sp_port* port_ = nullptr;
    std::string name_;
    FlowControl flow_;
};

}  // namespace caustic::machine
