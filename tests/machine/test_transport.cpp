// Transports without hardware: libserialport's enumeration and open errors,
// the termios transport over a pty (settings, bytes both ways, XON/XOFF,
// hang-up), and the per-port lock refusing a second sender.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <thread>

#include "caustic/core/util/error.h"
#include "caustic/machine/port_lock.h"
#include "caustic/machine/serial_transport.h"
#include "caustic/machine/termios_transport.h"
#include "test_support.h"

namespace caustic::machine {
namespace {

using namespace std::chrono_literals;

// Reads until `want` bytes arrived or 5 s passed.
std::string readSome(Transport& t, std::size_t want) {
    std::string got;
    char buf[4096];
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (got.size() < want && std::chrono::steady_clock::now() < deadline)
        got.append(buf, t.read(buf, sizeof buf, 100ms));
    return got;
}

std::string throwsInput(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no InputError)";
}

TEST(SerialPorts, EnumerationRunsAndEveryPortHasAName) {
    const auto ports = listSerialPorts();
    for (const PortInfo& p : ports) {
        EXPECT_FALSE(p.name.empty());
        EXPECT_TRUE(p.transport == "native" || p.transport == "usb" || p.transport == "bluetooth") << p.transport;
    }
}

TEST(SerialPorts, LibserialportDoesNotKnowAPtyButOpenTransportOpensIt) {
    PseudoTerminal pty = openPseudoTerminal();
    EXPECT_FALSE(isSerialPort(pty.slave_path));
    SerialSettings s;
    s.flow = FlowControl::xonxoff;
    auto t = openTransport(pty.slave_path, s);
    EXPECT_EQ(t->name(), pty.slave_path);
    ::close(pty.master_fd);
    ::close(pty.slave_fd);
}

TEST(SerialPorts, OpenErrorsNameThePortAndTheCause) {
    EXPECT_NE(throwsInput([] { openTransport("/dev/ttyUSB97", {}); }).find("/dev/ttyUSB97: no such port"),
              std::string::npos);
    EXPECT_NE(throwsInput([] { SerialTransport("/dev/ttyUSB97", {}); }).find("no such serial port"), std::string::npos);
    test::TempDir dir;
    test::writeBytes(dir / "file", "x");
    EXPECT_NE(throwsInput([&] { openTransport((dir / "file").string(), {}); }).find("not a character device"),
              std::string::npos);
    EXPECT_NE(throwsInput([] { openTransport("/dev/null", {}); }).find("not a terminal"), std::string::npos);
    // A pty has no modem lines: hardware flow control is refused with the way out.
    PseudoTerminal pty = openPseudoTerminal();
    SerialSettings hw;
    hw.flow = FlowControl::rtscts;
    EXPECT_NE(throwsInput([&] { openTransport(pty.slave_path, hw); }).find("use --flow xonxoff or none"),
              std::string::npos);
    ::close(pty.master_fd);
    ::close(pty.slave_fd);
}

TEST(SerialPorts, PermissionDeniedIsNamed) {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to drop to another user";
    PseudoTerminal pty = openPseudoTerminal();
    ASSERT_EQ(::chmod(pty.slave_path.c_str(), 0600), 0);
    int pipefd[2];
    ASSERT_EQ(::pipe(pipefd), 0);
    const pid_t child = ::fork();
    if (child == 0) {
        ::close(pipefd[0]);
        std::string msg = "(no error)";
        if (::setgid(65534) == 0 && ::setuid(65534) == 0) {
            try {
                SerialSettings s;
                s.flow = FlowControl::none;
                openTransport(pty.slave_path, s);
            } catch (const std::exception& e) {
                msg = e.what();
            }
        }
        if (::write(pipefd[1], msg.data(), msg.size()) < 0) _exit(2);
        _exit(0);
    }
    ::close(pipefd[1]);
    char buf[512];
    const ssize_t n = ::read(pipefd[0], buf, sizeof buf);
    ::close(pipefd[0]);
    int status = 0;
    ::waitpid(child, &status, 0);
    const std::string msg(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
    EXPECT_NE(msg.find("permission denied"), std::string::npos) << msg;
    ::close(pty.master_fd);
    ::close(pty.slave_fd);
}

// What a child process running as nobody gets when it opens `path`.
std::string openAsNobody(const std::string& path) {
    int pipefd[2];
    if (::pipe(pipefd) != 0) return "(pipe failed)";
    const pid_t child = ::fork();
    if (child == 0) {
        ::close(pipefd[0]);
        std::string msg = "(no error)";
        if (::setgid(65534) == 0 && ::setuid(65534) == 0) {
            try {
                SerialSettings s;
                s.flow = FlowControl::none;
                openTransport(path, s);
            } catch (const std::exception& e) {
                msg = e.what();
            }
        }
        if (::write(pipefd[1], msg.data(), msg.size()) < 0) _exit(2);
        _exit(0);
    }
    ::close(pipefd[1]);
    char buf[512];
    const ssize_t n = ::read(pipefd[0], buf, sizeof buf);
    ::close(pipefd[0]);
    ::waitpid(child, nullptr, 0);
    return std::string(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
}

TEST(SerialPorts, ABusyPortIsNamed) {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to drop to another user";
    PseudoTerminal pty = openPseudoTerminal();
    ASSERT_EQ(::chmod(pty.slave_path.c_str(), 0666), 0);
    SerialSettings s;
    s.flow = FlowControl::none;
    TermiosTransport holder(pty.slave_path, s);  // opens it exclusively
    const std::string msg = openAsNobody(pty.slave_path);
    EXPECT_NE(msg.find(pty.slave_path + ": the port is busy"), std::string::npos) << msg;
    ::close(pty.master_fd);
    ::close(pty.slave_fd);
}

TEST(SerialPorts, SettingsAreCheckedAndNamed) {
    EXPECT_EQ(parseFlowControl("dtrdsr"), FlowControl::dtrdsr);
    EXPECT_EQ(parseParity("even"), Parity::even);
    EXPECT_NE(throwsInput([] { parseFlowControl("cts"); }).find("--flow must be"), std::string::npos);
    SerialSettings s;
    s.baud = 0;
    EXPECT_NE(throwsInput([&] { checkSettings(s); }).find("--baud"), std::string::npos);
    s = {};
    s.data_bits = 9;
    EXPECT_NE(throwsInput([&] { checkSettings(s); }).find("--data-bits"), std::string::npos);
    s = {};
    s.stop_bits = 3;
    EXPECT_NE(throwsInput([&] { checkSettings(s); }).find("--stop-bits"), std::string::npos);
}

TEST(TermiosTransport, AppliesBaudAndStopBitsToAPtyInRawMode) {
    // (A pty keeps the baud and stop bits it is given but forces 8 data bits
    // without parity; those are checked on a UART below.)
    PseudoTerminal pty = openPseudoTerminal();
    SerialSettings s;
    s.baud = 19200;
    s.stop_bits = 2;
    s.flow = FlowControl::none;
    TermiosTransport t(pty.slave_path, s);
    termios tio{};
    ASSERT_EQ(::tcgetattr(t.fd(), &tio), 0);
    EXPECT_EQ(::cfgetospeed(&tio), static_cast<speed_t>(B19200));
    EXPECT_TRUE(tio.c_cflag & CSTOPB);
    EXPECT_FALSE(tio.c_iflag & IXON);  // XON/XOFF is ours, not the kernel's
    EXPECT_FALSE(tio.c_lflag & (ECHO | ICANON));
    EXPECT_FALSE(tio.c_oflag & OPOST);
    ::close(pty.master_fd);
    ::close(pty.slave_fd);
}

// The first native UART that opens (a machine without one skips).
std::optional<std::string> someUart() {
    for (const PortInfo& p : listSerialPorts()) {
        if (p.transport != "native") continue;
        try {
            SerialTransport t(p.name, {});
            return p.name;
        } catch (const InputError&) {}
    }
    return std::nullopt;
}

TEST(SerialTransport, SettingsRoundTripOnAUartWithoutADevice) {
    const auto uart = someUart();
    if (!uart) GTEST_SKIP() << "no UART to open";
    SerialSettings s;
    s.baud = 19200;
    s.data_bits = 7;
    s.parity = Parity::even;
    s.stop_bits = 2;
    for (FlowControl f : {FlowControl::none, FlowControl::rtscts, FlowControl::dtrdsr, FlowControl::xonxoff}) {
        s.flow = f;
        SerialTransport t(*uart, s);
        const SerialSettings back = t.settings();
        EXPECT_EQ(back.baud, 19200);
        EXPECT_EQ(back.data_bits, 7);
        EXPECT_EQ(back.parity, Parity::even);
        EXPECT_EQ(back.stop_bits, 2);
        EXPECT_EQ(back.flow, f) << toString(f);
    }
    // The termios transport takes the same settings on the same UART.
    s.flow = FlowControl::rtscts;
    TermiosTransport t(*uart, s);
    termios tio{};
    ASSERT_EQ(::tcgetattr(t.fd(), &tio), 0);
    EXPECT_EQ(tio.c_cflag & CSIZE, static_cast<tcflag_t>(CS7));
    EXPECT_TRUE(tio.c_cflag & PARENB);
    EXPECT_FALSE(tio.c_cflag & PARODD);
    EXPECT_TRUE(tio.c_cflag & CSTOPB);
    EXPECT_TRUE(tio.c_cflag & CRTSCTS);
}

TEST(SerialTransport, PermissionDeniedOnAUartIsNamed) {
    const auto uart = someUart();
    if (!uart || ::geteuid() != 0) GTEST_SKIP() << "needs root and a UART";
    struct stat st {};
    if (::stat(uart->c_str(), &st) != 0 || (st.st_mode & 0006)) GTEST_SKIP() << "the UART is open to everyone";
    int pipefd[2];
    ASSERT_EQ(::pipe(pipefd), 0);
    const pid_t child = ::fork();
    if (child == 0) {
        ::close(pipefd[0]);
        std::string msg = "(no error)";
        if (::setgid(65534) == 0 && ::setuid(65534) == 0) {
            try {
                SerialTransport t(*uart, {});
            } catch (const std::exception& e) {
                msg = e.what();
            }
        }
        if (::write(pipefd[1], msg.data(), msg.size()) < 0) _exit(2);
        _exit(0);
    }
    ::close(pipefd[1]);
    char buf[512];
    const ssize_t n = ::read(pipefd[0], buf, sizeof buf);
    ::close(pipefd[0]);
    ::waitpid(child, nullptr, 0);
    const std::string msg(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
    EXPECT_NE(msg.find(*uart + ": permission denied"), std::string::npos) << msg;
}

TEST(TermiosTransport, BytesGoBothWaysThroughAPty) {
    PseudoTerminal pty = openPseudoTerminal();
    SerialSettings s;
    s.flow = FlowControl::none;
    TermiosTransport host(pty.slave_path, s);
    TermiosTransport device(pty.master_fd, "device", FlowControl::none);
    std::string big;
    for (int k = 0; k < 50000; ++k) big += static_cast<char>('A' + k % 26);
    big += "\r\n;";
    // The device reads while the host writes (the pty holds only a few KB).
    std::string got;
    std::thread reader([&] { got = readSome(device, big.size()); });
    std::size_t sent = 0;
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (sent < big.size() && std::chrono::steady_clock::now() < deadline)
        sent += host.write(std::string_view(big).substr(sent), 100ms);
    reader.join();
    EXPECT_EQ(sent, big.size());
    EXPECT_EQ(got, big);
    ASSERT_EQ(device.write("ok\r\nerror:20\r\n", 1000ms), 14u);
    EXPECT_EQ(readSome(host, 14), "ok\r\nerror:20\r\n");
    ::close(pty.slave_fd);
}

TEST(TermiosTransport, XoffStopsTheWriterAndXonReleasesIt) {
    PseudoTerminal pty = openPseudoTerminal();
    SerialSettings s;
    s.flow = FlowControl::xonxoff;
    TermiosTransport host(pty.slave_path, s);
    TermiosTransport device(pty.master_fd, "device", FlowControl::none);
    EXPECT_TRUE(host.clearToSend());
    ASSERT_EQ(device.write(std::string("12") + kXoff + "3", 1000ms), 4u);
    // The XOFF is taken out of the stream; the data bytes around it are kept.
    EXPECT_EQ(readSome(host, 3), "123");
    EXPECT_FALSE(host.clearToSend());
    EXPECT_EQ(host.write("Z1,2,3;", 50ms), 0u);  // held back, returns on its timeout
    ASSERT_EQ(device.write(std::string(1, kXon), 1000ms), 1u);
    EXPECT_EQ(host.write("Z1,2,3;", 1000ms), 7u);
    EXPECT_TRUE(host.clearToSend());
    EXPECT_EQ(readSome(device, 7), "Z1,2,3;");
    ::close(pty.slave_fd);
}

TEST(TermiosTransport, TheOtherEndClosingIsALinkError) {
    PseudoTerminal pty = openPseudoTerminal();
    SerialSettings s;
    s.flow = FlowControl::none;
    TermiosTransport host(pty.slave_path, s);
    ::close(pty.slave_fd);
    ::close(pty.master_fd);
    char buf[16];
    EXPECT_THROW(
        {
            for (int k = 0; k < 50; ++k) host.read(buf, sizeof buf, 100ms);
        },
        LinkError);
}

TEST(PortLock, ASecondSenderIsRefusedWithTheHoldersName) {
    test::TempDir dir;
    ::setenv("CAUSTIC_LOCK_DIR", dir.path().c_str(), 1);
    const std::string port = "/dev/pts/test-lock";
    {
        PortLock first(port, "caustic send first.rml");
        EXPECT_EQ(first.file().parent_path(), dir.path());
        ASSERT_TRUE(lockHolder(port).has_value());
        EXPECT_NE(lockHolder(port)->find("caustic send first.rml"), std::string::npos);
        // Another process (flock locks are per open file, so a fork is a real second sender).
        int pipefd[2];
        ASSERT_EQ(::pipe(pipefd), 0);
        const pid_t child = ::fork();
        if (child == 0) {
            ::close(pipefd[0]);
            std::string msg = "(taken)";
            try {
                PortLock second(port, "caustic send second.rml");
            } catch (const InputError& e) {
                msg = e.what();
            }
            if (::write(pipefd[1], msg.data(), msg.size()) < 0) _exit(2);
            _exit(0);
        }
        ::close(pipefd[1]);
        char buf[512];
        const ssize_t n = ::read(pipefd[0], buf, sizeof buf);
        ::close(pipefd[0]);
        ::waitpid(child, nullptr, 0);
        const std::string msg(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
        EXPECT_NE(msg.find("in use by pid " + std::to_string(::getpid()) + ": caustic send first.rml"),
                  std::string::npos)
            << msg;
    }
    // Released: free again, and taken by the next one.
    EXPECT_FALSE(lockHolder(port).has_value());
    PortLock again(port, "caustic send third.rml");
    ::unsetenv("CAUSTIC_LOCK_DIR");
}

}  // namespace
}  // namespace caustic::machine
