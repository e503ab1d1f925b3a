#include "caustic/machine/device_link.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

namespace caustic::machine {

SimulatedLink::SimulatedLink(Device& device, double bytes_per_s, bool flow_control)
    : device_(device), byte_s_(bytes_per_s > 0.0 ? 1.0 / bytes_per_s : 0.0), flow_control_(flow_control) {}

void SimulatedLink::sleep(Millis timeout) {
    device_.advanceTo(device_.nowS() + 1e-3 * static_cast<double>(timeout.count()));
}

std::size_t SimulatedLink::write(std::string_view bytes, Millis timeout) {
    if (closed_) throw LinkError("simulator: the link is closed");
    const double deadline = device_.nowS() + 1e-3 * static_cast<double>(timeout.count());
    std::size_t sent = 0;
    while (sent < bytes.size()) {
        // An escape (ESC '.' letter) is a query the device takes on arrival, also with its
        // buffer full: it goes out whatever the handshake says (RML-1's own ESC.B handshake
        // depends on this). Everything else waits for the line.
        if (bytes[sent] == 0x1b) escape_left_ = 3;
        if (escape_left_ == 0 && flow_control_ && !device_.flowReady()) {
            // Wait for the line on the device's clock: until its next event or the deadline.
            const double next = std::min(device_.nextEventS(), deadline);
            if (!(next > device_.nowS()) || !std::isfinite(next)) {
                if (device_.nowS() >= deadline) break;
                device_.advanceTo(deadline);
                if (!device_.flowReady()) break;
                continue;
            }
            device_.advanceTo(next);
            continue;
        }
        // One byte at a time while the line is up: the handshake is checked per byte.
        if (byte_s_ > 0.0) device_.advanceTo(device_.nowS() + byte_s_);
        device_.receive(bytes.substr(sent, 1));
        ++sent;
        if (escape_left_ > 0) --escape_left_;
        pending_ += device_.takeOutput();
    }
    return sent;
}

std::size_t SimulatedLink::read(char* buffer, std::size_t size, Millis timeout) {
    if (closed_) throw LinkError("simulator: the link is closed");
    pending_ += device_.takeOutput();
    if (pending_.empty()) {
        const double deadline = device_.nowS() + 1e-3 * static_cast<double>(timeout.count());
        while (pending_.empty() && device_.nowS() < deadline) {
            device_.advanceTo(std::min(deadline, device_.nextEventS()));
            pending_ += device_.takeOutput();
        }
    }
    const std::size_t n = std::min(size, pending_.size());
    std::memcpy(buffer, pending_.data(), n);
    pending_.erase(0, n);
    return n;
}

ServeEnd serveDevice(Device& device, Transport& link, const ServeOptions& o) {
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    const double dev0 = device.nowS();
    auto deviceNow = [&] { return dev0 + o.time_scale * std::chrono::duration<double>(Clock::now() - t0).count(); };
    auto last_activity = Clock::now();
    bool xoff_sent = false;
    auto last_xoff = Clock::now();
    std::size_t logged = device.executed().size();
    char buf[4096];
    for (;;) {
        if (o.stop && o.stop->load()) return ServeEnd::stopped;
        // How long to wait for input: until the device's next event, at most 20 ms.
        double wait_s = 0.02;
        const double next = device.nextEventS();
        if (std::isfinite(next)) wait_s = std::clamp((next - deviceNow()) / o.time_scale, 0.0, 0.02);
        std::size_t n = 0;
        try {
            n = link.read(buf, sizeof buf, Millis(static_cast<long>(std::ceil(wait_s * 1000.0))));
        } catch (const LinkError&) {
            return ServeEnd::link_closed;
        }
        device.advanceTo(std::max(device.nowS(), deviceNow()));
        if (n > 0) {
            device.receive(std::string_view(buf, n));
            last_activity = Clock::now();
        }
        std::string out = device.takeOutput();
        // The handshake as XOFF / XON.
        // (XOFF again every 50 ms while it holds: a new sender flushes what was sent before it came.)
        if (!device.flowReady() && (!xoff_sent || Clock::now() - last_xoff > std::chrono::milliseconds(50))) {
            out.push_back(kXoff);
            xoff_sent = true;
            last_xoff = Clock::now();
        } else if (device.flowReady() && xoff_sent) {
            out.push_back(kXon);
            xoff_sent = false;
        }
        if (!out.empty()) {
            try {
                std::size_t done = 0;
                while (done < out.size()) {
                    const std::size_t w = link.write(std::string_view(out).substr(done), Millis(1000));
                    if (w == 0) break;
                    done += w;
                }
            } catch (const LinkError&) {
                return ServeEnd::link_closed;
            }
        }
        const auto& ex = device.executed();
        bool hangup = false;
        for (; logged < ex.size(); ++logged) {
            if (o.on_executed) o.on_executed(ex[logged]);
            hangup |= o.hangup_after_commands >= 0 && static_cast<long>(logged + 1) >= o.hangup_after_commands;
        }
        if (hangup) {
            link.close();
            return ServeEnd::hangup;
        }
        if (std::isfinite(device.nextEventS())) last_activity = Clock::now();
        if (o.idle_exit_s > 0.0 && std::chrono::duration<double>(Clock::now() - last_activity).count() > o.idle_exit_s)
            return ServeEnd::idle;
    }
}

}  // namespace caustic::machine
