#include "caustic/machine/termios_transport.h"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "caustic/core/util/error.h"

namespace caustic::machine {
namespace {

using SteadyClock = std::chrono::steady_clock;

std::string errnoText(int e) { return std::strerror(e); }

speed_t speedCode(int baud) {
    switch (baud) {
        case 1200:
            return B1200;
        case 2400:
            return B2400;
        case 4800:
            return B4800;
        case 9600:
            return B9600;
        case 19200:
            return B19200;
        case 38400:
            return B38400;
        case 57600:
            return B57600;
        case 115200:
            return B115200;
        case 230400:
            return B230400;
        case 460800:
            return B460800;
        case 921600:
            return B921600;
        default:
            return 0;
    }
}

void makeRaw(int fd, const std::string& name) {
    termios t{};
    if (::tcgetattr(fd, &t) != 0) throw InputError(name + ": not a terminal (" + errnoText(errno) + ")");
    ::cfmakeraw(&t);
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    if (::tcsetattr(fd, TCSANOW, &t) != 0) throw InputError(name + ": cannot set raw mode (" + errnoText(errno) + ")");
}

void applySettings(int fd, const std::string& name, const SerialSettings& s) {
    termios t{};
    if (::tcgetattr(fd, &t) != 0) throw InputError(name + ": not a terminal (" + errnoText(errno) + ")");
    ::cfmakeraw(&t);
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    const speed_t speed = speedCode(s.baud);
    if (speed == 0)
        throw InputError(name + ": a terminal opened through termios takes a standard baud rate, got " +
                         std::to_string(s.baud));
    ::cfsetispeed(&t, speed);
    ::cfsetospeed(&t, speed);
    t.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | PARODD | CMSPAR | CSTOPB | CRTSCTS);
    t.c_cflag |= CLOCAL | CREAD;
    switch (s.data_bits) {
        case 5:
            t.c_cflag |= CS5;
            break;
        case 6:
            t.c_cflag |= CS6;
            break;
        case 7:
            t.c_cflag |= CS7;
            break;
        default:
            t.c_cflag |= CS8;
            break;
    }
    switch (s.parity) {
        case Parity::none:
            break;
        case Parity::odd:
            t.c_cflag |= PARENB | PARODD;
            break;
        case Parity::even:
            t.c_cflag |= PARENB;
            break;
        case Parity::mark:
            t.c_cflag |= PARENB | PARODD | CMSPAR;
            break;
        case Parity::space:
            t.c_cflag |= PARENB | CMSPAR;
            break;
    }
    if (s.stop_bits == 2) t.c_cflag |= CSTOPB;
    // XON/XOFF in user space (see the header); RTS/CTS by the kernel. DTR/DSR
    // has no kernel support: clearToSend() reads DSR and the writer waits.
    t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
    if (s.flow == FlowControl::rtscts) t.c_cflag |= CRTSCTS;
    if (::tcsetattr(fd, TCSANOW, &t) != 0)
        throw InputError(name + ": cannot apply the serial settings (" + errnoText(errno) + ")");
}

}  // namespace

TermiosTransport::TermiosTransport(const std::string& path, const SerialSettings& settings)
    : name_(path), flow_(settings.flow) {
    checkSettings(settings);
    fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) {
        const int e = errno;
        if (e == ENOENT) throw InputError(path + ": no such port");
        if (e == EACCES || e == EPERM)
            throw InputError(path + ": permission denied (is the user in the port's group, e.g. dialout?)");
        if (e == EBUSY) throw InputError(path + ": the port is busy (another program has it open exclusively)");
        throw InputError(path + ": cannot open (" + errnoText(e) + ")");
    }
    try {
        if (!::isatty(fd_)) throw InputError(path + ": not a terminal, so not a serial port");
        if (settings.flow == FlowControl::rtscts || settings.flow == FlowControl::dtrdsr) {
            int lines = 0;
            if (::ioctl(fd_, TIOCMGET, &lines) != 0)
                throw InputError(path + ": --flow " + toString(settings.flow) +
                                 " needs modem-control lines, which this terminal (a pseudo-terminal?) has not; use "
                                 "--flow xonxoff or none");
        }
        // Exclusive: a second open() of this terminal fails with EBUSY (except for root).
        ::ioctl(fd_, TIOCEXCL);
        applySettings(fd_, path, settings);
        ::tcflush(fd_, TCIOFLUSH);  // nothing stale from an earlier session
    } catch (...) {
        ::close(fd_);
        fd_ = -1;
        throw;
    }
}

TermiosTransport::TermiosTransport(int fd, std::string name, FlowControl flow)
    : fd_(fd), name_(std::move(name)), flow_(flow) {
    const int flags = ::fcntl(fd_, F_GETFL);
    ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
    makeRaw(fd_, name_);
}

TermiosTransport::~TermiosTransport() { close(); }

void TermiosTransport::close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

double TermiosTransport::nowS() const {
    return std::chrono::duration<double>(SteadyClock::now().time_since_epoch()).count();
}

void TermiosTransport::sleep(Millis timeout) {
    if (timeout.count() > 0) ::poll(nullptr, 0, static_cast<int>(timeout.count()));
}

bool TermiosTransport::fill(Millis timeout) {
    if (fd_ < 0) throw LinkError(name_ + ": the link is closed");
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
    if (r < 0) {
        if (errno == EINTR) return false;
        throw LinkError(name_ + ": poll failed (" + errnoText(errno) + ")");
    }
    if (r == 0) return false;
    char chunk[4096];
    const ssize_t n = ::read(fd_, chunk, sizeof chunk);
    if (n < 0) {
        if (errno == EAGAIN || errno == EINTR) return false;
        throw LinkError(name_ + ": the link went away (" + errnoText(errno) + ")");
    }
    if (n == 0) {
        if (p.revents & (POLLHUP | POLLERR)) throw LinkError(name_ + ": the link went away (hang-up)");
        return false;
    }
    for (ssize_t k = 0; k < n; ++k) {
        const char c = chunk[k];
        if (flow_ == FlowControl::xonxoff && c == kXoff)
            xoff_ = true;
        else if (flow_ == FlowControl::xonxoff && c == kXon)
            xoff_ = false;
        else
            pending_.push_back(c);
    }
    return true;
}

bool TermiosTransport::clearToSend() {
    if (fd_ < 0) return false;
    switch (flow_) {
        case FlowControl::none:
            return true;
        case FlowControl::xonxoff:
            while (fill(Millis(0))) {}
            return !xoff_;
        case FlowControl::rtscts:
        case FlowControl::dtrdsr: {
            int lines = 0;
            if (::ioctl(fd_, TIOCMGET, &lines) != 0) return true;
            return (lines & (flow_ == FlowControl::rtscts ? TIOCM_CTS : TIOCM_DSR)) != 0;
        }
    }
    return true;
}

std::size_t TermiosTransport::queuedBytes() {
    int n = 0;
    if (fd_ < 0 || ::ioctl(fd_, TIOCOUTQ, &n) != 0 || n < 0) return 0;
    return static_cast<std::size_t>(n);
}

std::size_t TermiosTransport::write(std::string_view bytes, Millis timeout) {
    if (fd_ < 0) throw LinkError(name_ + ": the link is closed");
    const auto deadline = SteadyClock::now() + timeout;
    auto left = [&] {
        const auto d = std::chrono::duration_cast<Millis>(deadline - SteadyClock::now());
        return d.count() > 0 ? d : Millis(0);
    };
    std::size_t written = 0;
    while (written < bytes.size()) {
        if (flow_ == FlowControl::xonxoff) {
            while (fill(Millis(0))) {}
            // An RML-1 escape (ESC '.' letter) is a query the device takes on arrival: it goes past XOFF.
            if (xoff_ && !(bytes[written] == 0x1b || (written > 0 && bytes[written - 1] == 0x1b) ||
                           (written > 1 && bytes[written - 2] == 0x1b))) {
                // Wait for XON: block on input, never spin.
                if (left().count() == 0) break;
                fill(std::min(left(), Millis(50)));
                continue;
            }
        } else if (flow_ == FlowControl::dtrdsr && !clearToSend()) {
            if (left().count() == 0) break;
            sleep(std::min(left(), Millis(2)));  // DSR has no wake-up event; a short sleep, not a spin
            continue;
        }
        pollfd p{fd_, POLLOUT, 0};
        const int r = ::poll(&p, 1, static_cast<int>(left().count()));
        if (r < 0 && errno != EINTR) throw LinkError(name_ + ": poll failed (" + errnoText(errno) + ")");
        if (r > 0 && (p.revents & (POLLHUP | POLLERR))) throw LinkError(name_ + ": the link went away (hang-up)");
        if (r > 0 && (p.revents & POLLOUT)) {
            // XON/XOFF: one small piece at a time, so that an XOFF stops us within it.
            std::size_t piece = bytes.size() - written;
            if (flow_ == FlowControl::xonxoff) piece = std::min<std::size_t>(piece, xoff_ ? 1 : 64);
            const ssize_t n = ::write(fd_, bytes.data() + written, piece);
            if (n < 0) {
                if (errno == EAGAIN || errno == EINTR) continue;
                throw LinkError(name_ + ": the link went away (" + errnoText(errno) + ")");
            }
            written += static_cast<std::size_t>(n);
            continue;
        }
        if (left().count() == 0) break;
    }
    return written;
}

std::size_t TermiosTransport::read(char* buffer, std::size_t size, Millis timeout) {
    if (pending_.empty()) {
        const auto deadline = SteadyClock::now() + timeout;
        while (pending_.empty()) {
            const auto d = std::chrono::duration_cast<Millis>(deadline - SteadyClock::now());
            if (!fill(d.count() > 0 ? d : Millis(0)) && SteadyClock::now() >= deadline) break;
        }
    }
    const std::size_t n = std::min(size, pending_.size());
    std::memcpy(buffer, pending_.data(), n);
    pending_.erase(0, n);
    return n;
}

PseudoTerminal openPseudoTerminal() {
    PseudoTerminal p;
    char name[256] = {};
    if (::openpty(&p.master_fd, &p.slave_fd, name, nullptr, nullptr) != 0)
        throw std::runtime_error(std::string("openpty failed: ") + errnoText(errno));
    ::fcntl(p.master_fd, F_SETFD, FD_CLOEXEC);
    ::fcntl(p.slave_fd, F_SETFD, FD_CLOEXEC);
    p.slave_path = name;
    makeRaw(p.slave_fd, p.slave_path);
    makeRaw(p.master_fd, p.slave_path + " (master)");
    return p;
}

}  // namespace caustic::machine
