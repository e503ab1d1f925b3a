#include "caustic/machine/serial_transport.h"

#include <libserialport.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>

#include "caustic/core/util/error.h"
#include "caustic/machine/termios_transport.h"

namespace caustic::machine {
namespace {

std::string str(const char* s) { return s ? std::string(s) : std::string(); }

std::string lastError() {
    char* m = sp_last_error_message();
    std::string s = str(m);
    sp_free_error_message(m);
    return s;
}

struct PortFree {
    void operator()(sp_port* p) const { sp_free_port(p); }
};
using PortPtr = std::unique_ptr<sp_port, PortFree>;

sp_parity toSp(Parity p) {
    switch (p) {
        case Parity::none:
            return SP_PARITY_NONE;
        case Parity::odd:
            return SP_PARITY_ODD;
        case Parity::even:
            return SP_PARITY_EVEN;
        case Parity::mark:
            return SP_PARITY_MARK;
        case Parity::space:
            return SP_PARITY_SPACE;
    }
    return SP_PARITY_NONE;
}

sp_flowcontrol toSp(FlowControl f) {
    switch (f) {
        case FlowControl::none:
            return SP_FLOWCONTROL_NONE;
        case FlowControl::rtscts:
            return SP_FLOWCONTROL_RTSCTS;
        case FlowControl::dtrdsr:
            return SP_FLOWCONTROL_DTRDSR;
        case FlowControl::xonxoff:
            return SP_FLOWCONTROL_XONXOFF;
    }
    return SP_FLOWCONTROL_NONE;
}

}  // namespace

std::string toString(FlowControl flow) {
    switch (flow) {
        case FlowControl::none:
            return "none";
        case FlowControl::rtscts:
            return "rtscts";
        case FlowControl::dtrdsr:
            return "dtrdsr";
        case FlowControl::xonxoff:
            return "xonxoff";
    }
    return "?";
}

std::string toString(Parity parity) {
    switch (parity) {
        case Parity::none:
            return "none";
        case Parity::odd:
            return "odd";
        case Parity::even:
            return "even";
        case Parity::mark:
            return "mark";
        case Parity::space:
            return "space";
    }
    return "?";
}

FlowControl parseFlowControl(const std::string& text, const std::string& flag) {
    for (FlowControl f : {FlowControl::none, FlowControl::rtscts, FlowControl::dtrdsr, FlowControl::xonxoff})
        if (text == toString(f)) return f;
    throw InputError(flag + " must be rtscts, dtrdsr, xonxoff or none, got '" + text + "'");
}

Parity parseParity(const std::string& text, const std::string& flag) {
    for (Parity p : {Parity::none, Parity::odd, Parity::even, Parity::mark, Parity::space})
        if (text == toString(p)) return p;
    throw InputError(flag + " must be none, odd, even, mark or space, got '" + text + "'");
}

void checkSettings(const SerialSettings& s) {
    if (s.baud <= 0)
        throw InputError("--baud must be a positive number of bits per second, got " + std::to_string(s.baud));
    if (s.data_bits < 5 || s.data_bits > 8)
        throw InputError("--data-bits must be 5, 6, 7 or 8, got " + std::to_string(s.data_bits));
    if (s.stop_bits != 1 && s.stop_bits != 2)
        throw InputError("--stop-bits must be 1 or 2, got " + std::to_string(s.stop_bits));
}

std::vector<PortInfo> listSerialPorts() {
    sp_port** list = nullptr;
    if (sp_list_ports(&list) != SP_OK) throw std::runtime_error("cannot list the serial ports: " + lastError());
    std::vector<PortInfo> out;
    for (sp_port** p = list; *p; ++p) {
        PortInfo info;
        info.name = str(sp_get_port_name(*p));
        info.description = str(sp_get_port_description(*p));
        switch (sp_get_port_transport(*p)) {
            case SP_TRANSPORT_NATIVE:
                info.transport = "native";
                break;
            case SP_TRANSPORT_USB:
                info.transport = "usb";
                break;
            case SP_TRANSPORT_BLUETOOTH:
                info.transport = "bluetooth";
                break;
        }
        if (sp_get_port_transport(*p) == SP_TRANSPORT_USB) {
            sp_get_port_usb_vid_pid(*p, &info.usb_vid, &info.usb_pid);
            info.manufacturer = str(sp_get_port_usb_manufacturer(*p));
            info.product = str(sp_get_port_usb_product(*p));
            info.serial = str(sp_get_port_usb_serial(*p));
        }
        out.push_back(std::move(info));
    }
    sp_free_port_list(list);
    return out;
}

bool isSerialPort(const std::string& path) {
    sp_port* p = nullptr;
    if (sp_get_port_by_name(path.c_str(), &p) != SP_OK) return false;
    sp_free_port(p);
    return true;
}

SerialTransport::SerialTransport(const std::string& path, const SerialSettings& s) : name_(path), flow_(s.flow) {
    checkSettings(s);
    sp_port* raw = nullptr;
    if (sp_get_port_by_name(path.c_str(), &raw) != SP_OK) throw InputError(path + ": no such serial port");
    PortPtr port(raw);
    if (sp_open(port.get(), SP_MODE_READ_WRITE) != SP_OK) {
        const int e = sp_last_error_code();
        if (e == ENOENT || e == ENODEV || e == ENXIO) throw InputError(path + ": no such port (unplugged?)");
        if (e == EACCES || e == EPERM)
            throw InputError(path + ": permission denied (is the user in the port's group, e.g. dialout?)");
        if (e == EBUSY) throw InputError(path + ": the port is busy (another program has it open)");
        throw InputError(path + ": cannot open (" + lastError() + ")");
    }
    auto check = [&](sp_return r, const std::string& what) {
        if (r != SP_OK) {
            const std::string why = r == SP_ERR_FAIL   ? lastError()
                                    : r == SP_ERR_SUPP ? "not supported by the port"
                                                       : "refused";
            sp_close(port.get());
            throw InputError(path + ": cannot set " + what + " (" + why + ")");
        }
    };
    check(sp_set_baudrate(port.get(), s.baud), "baud " + std::to_string(s.baud));
    check(sp_set_bits(port.get(), s.data_bits), std::to_string(s.data_bits) + " data bits");
    check(sp_set_parity(port.get(), toSp(s.parity)), "parity " + toString(s.parity));
    check(sp_set_stopbits(port.get(), s.stop_bits), std::to_string(s.stop_bits) + " stop bits");
    // Linux has no DTR/DSR handshake in the kernel (libserialport says "not
    // supported"): DTR is raised and write() waits for DSR itself. RTS/CTS is
    // asked of libserialport and then checked on the descriptor, because
    // libserialport 0.1.1 was seen to leave CRTSCTS unset on a 16550A.
    if (s.flow == FlowControl::dtrdsr) {
        check(sp_set_flowcontrol(port.get(), SP_FLOWCONTROL_NONE), "flow control none");
        check(sp_set_dtr(port.get(), SP_DTR_ON), "DTR on");
    } else {
        check(sp_set_flowcontrol(port.get(), toSp(s.flow)), "flow control " + toString(s.flow));
    }
    int fd = -1;
    check(sp_get_port_handle(port.get(), &fd), "(no descriptor)");
    termios t{};
    if (::tcgetattr(fd, &t) == 0) {
        const bool want = s.flow == FlowControl::rtscts;
        if (((t.c_cflag & CRTSCTS) != 0) != want) {
            if (want)
                t.c_cflag |= CRTSCTS;
            else
                t.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS);
            if (::tcsetattr(fd, TCSANOW, &t) != 0) check(SP_ERR_FAIL, "flow control " + toString(s.flow));
        }
    }
    sp_flush(port.get(), SP_BUF_BOTH);
    port_ = port.release();
}

SerialTransport::~SerialTransport() { close(); }

void SerialTransport::close() {
    if (!port_) return;
    sp_close(port_);
    sp_free_port(port_);
    port_ = nullptr;
}

SerialSettings SerialTransport::settings() const {
    SerialSettings s;
    sp_port_config* c = nullptr;
    if (!port_ || sp_new_config(&c) != SP_OK) return s;
    if (sp_get_config(port_, c) == SP_OK) {
        sp_get_config_baudrate(c, &s.baud);
        sp_get_config_bits(c, &s.data_bits);
        sp_get_config_stopbits(c, &s.stop_bits);
        sp_parity p = SP_PARITY_NONE;
        sp_get_config_parity(c, &p);
        s.parity = p == SP_PARITY_ODD     ? Parity::odd
                   : p == SP_PARITY_EVEN  ? Parity::even
                   : p == SP_PARITY_MARK  ? Parity::mark
                   : p == SP_PARITY_SPACE ? Parity::space
                                          : Parity::none;
        // The flow control as the kernel has it (DTR/DSR is this transport's own).
        int fd = -1;
        termios t{};
        s.flow = FlowControl::none;
        if (flow_ == FlowControl::dtrdsr)
            s.flow = FlowControl::dtrdsr;
        else if (sp_get_port_handle(port_, &fd) == SP_OK && ::tcgetattr(fd, &t) == 0)
            s.flow = (t.c_cflag & CRTSCTS) ? FlowControl::rtscts
                     : (t.c_iflag & IXON)  ? FlowControl::xonxoff
                                           : FlowControl::none;
    }
    sp_free_config(c);
    return s;
}

std::size_t SerialTransport::write(std::string_view bytes, Millis timeout) {
    if (!port_) throw LinkError(name_ + ": the link is closed");
    if (flow_ == FlowControl::dtrdsr) {
        // Small pieces, each only while DSR is up and the previous one has left.
        const auto deadline = std::chrono::steady_clock::now() + timeout;
        std::size_t written = 0;
        while (written < bytes.size()) {
            if (clearToSend() && sp_output_waiting(port_) == 0) {
                const std::size_t piece = std::min<std::size_t>(16, bytes.size() - written);
                const sp_return r = sp_nonblocking_write(port_, bytes.data() + written, piece);
                if (r < 0) throw LinkError(name_ + ": write failed (" + lastError() + ")");
                written += static_cast<std::size_t>(r);
                continue;
            }
            if (std::chrono::steady_clock::now() >= deadline) break;
            sleep(Millis(2));  // no wake-up for a modem line with a timeout: a short sleep, not a spin
        }
        return written;
    }
    const sp_return r = sp_blocking_write(port_, bytes.data(), bytes.size(), static_cast<unsigned>(timeout.count()));
    if (r < 0) throw LinkError(name_ + ": write failed (" + lastError() + ")");
    return static_cast<std::size_t>(r);
}

std::size_t SerialTransport::read(char* buffer, std::size_t size, Millis timeout) {
    if (!port_) throw LinkError(name_ + ": the link is closed");
    const sp_return r = sp_blocking_read_next(port_, buffer, size, static_cast<unsigned>(timeout.count()));
    if (r < 0) throw LinkError(name_ + ": read failed, the port went away? (" + lastError() + ")");
    return static_cast<std::size_t>(r);
}

bool SerialTransport::clearToSend() {
    if (!port_) return false;
    if (flow_ != FlowControl::rtscts && flow_ != FlowControl::dtrdsr) return true;
    sp_signal sig{};
    if (sp_get_signals(port_, &sig) != SP_OK) return true;
    return (sig & (flow_ == FlowControl::rtscts ? SP_SIG_CTS : SP_SIG_DSR)) != 0;
}

std::size_t SerialTransport::queuedBytes() {
    if (!port_) return 0;
    const sp_return n = sp_output_waiting(port_);
    return n > 0 ? static_cast<std::size_t>(n) : 0;
}

double SerialTransport::nowS() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void SerialTransport::sleep(Millis timeout) {
    if (timeout.count() > 0) ::poll(nullptr, 0, static_cast<int>(timeout.count()));
}

std::unique_ptr<Transport> openTransport(const std::string& path, const SerialSettings& settings) {
    checkSettings(settings);
    if (isSerialPort(path)) return std::make_unique<SerialTransport>(path, settings);
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        if (errno == EACCES) throw InputError(path + ": permission denied");
        throw InputError(path + ": no such port (see `caustic ports`)");
    }
    if (!S_ISCHR(st.st_mode)) throw InputError(path + ": not a character device, so not a serial port");
    return std::make_unique<TermiosTransport>(path, settings);
}

}  // namespace caustic::machine
