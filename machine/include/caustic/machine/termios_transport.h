#pragma once
// A terminal through termios: a pseudo-terminal's either end, or any tty opened
// by path. XON/XOFF is handled here, in user space (the kernel's IXON is off),
// so that the sender sees XOFF as soon as it reads and writes nothing while it
// is outstanding; RTS/CTS and DTR/DSR need modem lines, which a pty has not.

#include <string>

#include "caustic/machine/transport.h"

namespace caustic::machine {

class TermiosTransport : public Transport {
  public:
    // Opens `path` (O_NOCTTY, non-blocking, exclusive), raw mode, `settings`.
    // Throws InputError for a missing path, no permission, a busy terminal, a
    // path that is not a terminal, or hardware flow control on a terminal
    // without modem lines (a pty).
    TermiosTransport(const std::string& path, const SerialSettings& settings);
    // Adopts an open terminal descriptor (a pty's master end, say); sets raw
    // mode. `flow` is what this end honours: a device simulator honours none.
    TermiosTransport(int fd, std::string name, FlowControl flow);
    ~TermiosTransport() override;

    std::size_t write(std::string_view bytes, Millis timeout) override;
    std::size_t read(char* buffer, std::size_t size, Millis timeout) override;
    bool clearToSend() override;
    std::size_t queuedBytes() override;
    double nowS() const override;
    void sleep(Millis timeout) override;
    void close() override;
    std::string name() const override { return name_; }

    int fd() const { return fd_; }

  private:
    // Reads what the kernel holds into pending_, stripping XON/XOFF; returns
    // false on a timeout. Throws LinkError on hang-up or an I/O error.
    bool fill(Millis timeout);

    int fd_ = -1;
    std::string name_;
    FlowControl flow_;
    bool xoff_ = false;    // an XOFF arrived and no XON since
    std::string pending_;  // bytes read while waiting to write, for the next read()
};

// A pseudo-terminal pair. The master end is the device's side in tests and in
// `caustic device-sim`; the slave's path is what `caustic send --port` opens.
struct PseudoTerminal {
    int master_fd = -1;
    int slave_fd = -1;       // kept open so that the master sees no hang-up between senders
    std::string slave_path;  // "/dev/pts/N"
};
// Throws std::runtime_error if the system has no ptys left.
PseudoTerminal openPseudoTerminal();

}  // namespace caustic::machine
