// CAN transport: two classic-CAN buses (a: arm a and the contact force,
// b: arm b), the frames of firmware/can/dualarm_vdc.dbc packed by the C codec
// cantools generates from it (build/can), CRC-8 and alive counter as in the
// firmware (can_crc.c).
//
// Ports: slcan (Lawicel text protocol) on a serial line or pseudo-terminal,
// e.g. the ones the controller process offers here (DIR/can0, DIR/can1); or
// SocketCAN (can0, can1) where the kernel has it.
//
// Per cycle: SYNC, JQ, JQD and WRIST on each bus. The answer is complete when
// CMD_A and CMD_B carry the cycle's alive counter (and, in lockstep, STATUS_A
// its cycle, where the controller sends one: every 10th cycle and whenever a
// mode is not 0). Range checks come before encoding: a finite value outside a
// signal's range is saturated to it (never onto the signal-not-available
// value, the most negative raw value) and counted; NaN and Inf go out as SNA
// and are counted.
#include <fcntl.h>
#include <net/if.h>
#include <poll.h>

#include <algorithm>
#include <deque>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "dualarm/can_frame_t.hpp"
#include "dualarm/command_t.hpp"
#include "dualarm/plant_state_t.hpp"
#include "rt.hpp"
#include "transport.hpp"
extern "C" {
#include "can_crc.h"
#include "dualarm_vdc.h"
}

namespace dp {
namespace {

constexpr uint32_t kBase[2] = {0x100u, 0x200u};
constexpr uint32_t kSync = 0x00, kCmd = 0x10, kJq = 0x20, kJqd = 0x21, kWrist = 0x30, kTauApplied = 0x31, kStatus = 0x1F0;
constexpr double kQ = 6.103515625e-05, kQd = 0.000244140625, kF = 0.02, kM = 0.005, kTau = 0.01;

struct Frame {
    int bus = 0;
    uint32_t id = 0;
    uint8_t dlc = 8;
    uint8_t d[8] = {};
};

// ------------------------------------------------------------ ports
class Port {
public:
    virtual ~Port() = default;
    virtual int fd() const = 0;
    virtual bool send(uint32_t id, const uint8_t *d, int dlc) = 0;
    // Read what is there; complete frames go to out. Returns lines that did not parse.
    virtual int read(std::vector<Frame> &out, int bus) = 0;
    // Frames that never went out because the peer did not take them (its queue full).
    virtual int64_t tx_dropped() const { return 0; }
};

int hexval(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

class SlcanPort final : public Port {
public:
    ~SlcanPort() override {
        if (fd_ >= 0) {
            const char c[] = "C\r";
            (void)::write(fd_, c, 2);
            ::close(fd_);
        }
    }
    bool open(const std::string &path, std::string &err) {
        fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
        if (fd_ < 0) {
            err = "cannot open slcan port " + path + ": " + std::strerror(errno);
            return false;
        }
        termios t;
        if (tcgetattr(fd_, &t) == 0) {   // raw: no echo, no line discipline
            cfmakeraw(&t);
            tcsetattr(fd_, TCSANOW, &t);
        }
        const char init[] = "C\rS8\rO\r";   // close, 1 Mbit/s, open (as python-can's slcan does)
        put(init, sizeof init - 1);
        return true;
    }
    int fd() const override { return fd_; }
    bool send(uint32_t id, const uint8_t *d, int dlc) override {
        static const char hex[] = "0123456789ABCDEF";
        char b[32];
        int n = 0;
        b[n++] = 't';
        b[n++] = hex[(id >> 8) & 0xF];
        b[n++] = hex[(id >> 4) & 0xF];
        b[n++] = hex[id & 0xF];
        b[n++] = hex[dlc & 0xF];
        for (int i = 0; i < dlc; ++i) {
            b[n++] = hex[d[i] >> 4];
            b[n++] = hex[d[i] & 0xF];
        }
        b[n++] = '\r';
        return put(b, size_t(n));
    }
    int read(std::vector<Frame> &out, int bus) override {
        char buf[1024];
        int bad = 0;
        ssize_t n;
        (void)flush();
        while ((n = ::read(fd_, buf, sizeof buf)) > 0) {
            for (ssize_t i = 0; i < n; ++i) {
                const char c = buf[i];
                if (c == '\r' || c == '\n' || c == '\a') {
                    if (!line_.empty()) bad += parse(out, bus) ? 0 : 1;
                    line_.clear();
                } else if (line_.size() < 64) {
                    line_ += c;
                } else {
                    line_.clear();
                    ++bad;
                }
            }
        }
        return bad;
    }

private:
    bool parse(std::vector<Frame> &out, int bus) {
        if (line_[0] != 't') return true;   // an acknowledgement or another command
        if (line_.size() < 5) return false;
        Frame f;
        f.bus = bus;
        for (int i = 1; i <= 3; ++i) {
            const int v = hexval(line_[size_t(i)]);
            if (v < 0) return false;
            f.id = (f.id << 4) | uint32_t(v);
        }
        const int dlc = hexval(line_[4]);
        if (dlc < 0 || dlc > 8 || line_.size() != size_t(5 + 2 * dlc)) return false;
        f.dlc = uint8_t(dlc);
        for (int i = 0; i < dlc; ++i) {
            const int hi = hexval(line_[size_t(5 + 2 * i)]), lo = hexval(line_[size_t(6 + 2 * i)]);
            if (hi < 0 || lo < 0) return false;
            f.d[i] = uint8_t(hi * 16 + lo);
        }
        out.push_back(f);
        return true;
    }
    // The adapter's transmit queue. A write never blocks the cycle thread: what the pseudo-terminal does
    // not take now waits here, line by line, and goes out at the next send or read. When the peer stops
    // reading (a stopped controller, a board that is away) and the queue is full, its oldest whole lines
    // give way (counted in tx_dropped()), as frames a bus delivers to a receiver whose FIFO is full are
    // lost; so the queue holds the newest frames, and the stream stays whole lines.
    static constexpr size_t kTxQueueBytes = 2048;   // about 9 cycles of one bus's frames
    bool put(const char *s, size_t n) {
        if (!flush()) return false;
        txq_.emplace_back(s, n);
        txq_bytes_ += n;
        while (txq_bytes_ > kTxQueueBytes && txq_.size() > 1 + (tx_front_off_ > 0 ? 1 : 0)) {
            auto victim = txq_.begin() + (tx_front_off_ > 0 ? 1 : 0);   // never a line half written
            txq_bytes_ -= victim->size();
            txq_.erase(victim);
            ++tx_dropped_;
        }
        return flush();
    }
    bool flush() {
        while (!txq_.empty()) {
            const std::string &l = txq_.front();
            const ssize_t w = ::write(fd_, l.data() + tx_front_off_, l.size() - tx_front_off_);
            if (w < 0) return errno == EAGAIN || errno == EINTR;
            tx_front_off_ += size_t(w);
            if (tx_front_off_ < l.size()) return true;   // the rest when there is room
            txq_bytes_ -= l.size();
            txq_.pop_front();
            tx_front_off_ = 0;
        }
        return true;
    }
    int64_t tx_dropped() const override { return tx_dropped_; }
    int fd_ = -1;
    std::string line_;
    std::deque<std::string> txq_;
    size_t txq_bytes_ = 0, tx_front_off_ = 0;
    int64_t tx_dropped_ = 0;
};

class SocketCanPort final : public Port {
    int64_t tx_dropped_ = 0;

public:
    ~SocketCanPort() override {
        if (fd_ >= 0) ::close(fd_);
    }
    bool open(const std::string &ifname, std::string &err) {
        fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
        if (fd_ < 0) {
            err = "SocketCAN: cannot open a CAN_RAW socket (" + std::string(std::strerror(errno)) +
                  "): this kernel has no CAN support; use --can-interface slcan";
            return false;
        }
        ifreq ifr{};
        std::strncpy(ifr.ifr_name, ifname.c_str(), IFNAMSIZ - 1);
        if (ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
            err = "SocketCAN: no interface " + ifname + " (" + std::strerror(errno) + ")";
            return false;
        }
        sockaddr_can addr{};
        addr.can_family = AF_CAN;
        addr.can_ifindex = ifr.ifr_ifindex;
        if (bind(fd_, reinterpret_cast<sockaddr *>(&addr), sizeof addr) < 0) {
            err = "SocketCAN: cannot bind " + ifname + " (" + std::strerror(errno) + ")";
            return false;
        }
        return true;
    }
    int fd() const override { return fd_; }
    bool send(uint32_t id, const uint8_t *d, int dlc) override {
        can_frame f{};
        f.can_id = id & CAN_SFF_MASK;
        f.can_dlc = uint8_t(dlc);
        std::memcpy(f.data, d, size_t(dlc));
        // never block the cycle thread: a frame the interface's queue cannot take now is lost and counted
        if (::write(fd_, &f, sizeof f) == ssize_t(sizeof f)) return true;
        if (errno != ENOBUFS && errno != EAGAIN) return false;
        ++tx_dropped_;
        return true;
    }
    int64_t tx_dropped() const override { return tx_dropped_; }
    int read(std::vector<Frame> &out, int bus) override {
        can_frame f;
        while (::read(fd_, &f, sizeof f) == ssize_t(sizeof f)) {
            if (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) continue;
            Frame x;
            x.bus = bus;
            x.id = f.can_id & CAN_SFF_MASK;
            x.dlc = f.can_dlc > 8 ? 8 : f.can_dlc;
            std::memcpy(x.d, f.data, x.dlc);
            out.push_back(x);
        }
        return 0;
    }

private:
    int fd_ = -1;
};

// ------------------------------------------------------------ codec (host side)
struct Encoder {
    int64_t *saturated, *not_available;
    // raw value of a signed physical signal of `bits` bits with scale s: saturated into
    // [min + s, max], NaN/Inf -> the SNA raw value (the most negative). Round half to even, as cantools.
    int32_t raw(double v, double s, int bits) {
        const int32_t lo = -(1 << (bits - 1)), hi = (1 << (bits - 1)) - 1;
        if (!std::isfinite(v)) {
            ++*not_available;
            return lo;
        }
        double r = std::nearbyint(v / s);
        if (r < lo + 1) {
            r = lo + 1;
            ++*saturated;
        } else if (r > hi) {
            r = hi;
            ++*saturated;
        }
        return int32_t(r);
    }
};

double sna(int32_t raw, int bits, double s) { return raw == -(1 << (bits - 1)) ? NAN : double(raw) * s; }
int alive_of(const uint8_t *d) { return (d[6] >> 4) & 0xF; }
void seal(Frame &f) { f.d[7] = can_crc8(f.id, f.d); }

// The 8 frames of wire cycle w: SYNC, JQ, JQD, WRIST on bus a, then on bus b.
void state_frames(Encoder &e, int64_t w, const dp_meas_t &m, int64_t applied, Frame out[8]) {
    const uint8_t alive = uint8_t(w & 0xF);
    // AppliedAge: 0 when the command of w - 1 was applied, n when the plant held that of w - 1 - n; 15: older or none
    const int64_t age = (applied < 0 || applied >= w) ? 15 : std::min<int64_t>(w - 1 - applied, 15);
    for (int b = 0; b < 2; ++b) {
        Frame *f = out + 4 * b;
        for (int i = 0; i < 4; ++i) f[i] = Frame{}, f[i].bus = b;
        f[0].id = kBase[b] + kSync;
        dualarm_vdc_sync_a_t s{};
        s.cycle = uint32_t(w & 0xFFFFFFFFLL);
        s.contact_force = int16_t(e.raw(b == 0 ? m.f_contact : 0.0, kF, 16));
        s.applied_age = uint8_t(age);
        s.alive = alive;
        dualarm_vdc_sync_a_pack(f[0].d, &s, 8);
        f[1].id = kBase[b] + kJq;
        dualarm_vdc_jq_a_t q{};
        q.q1 = e.raw(m.q[b][0], kQ, 17);
        q.q2 = e.raw(m.q[b][1], kQ, 17);
        q.q3 = e.raw(m.q[b][2], kQ, 17);
        q.alive = alive;
        dualarm_vdc_jq_a_pack(f[1].d, &q, 8);
        f[2].id = kBase[b] + kJqd;
        dualarm_vdc_jqd_a_t qd{};
        qd.qd1 = e.raw(m.qd[b][0], kQd, 17);
        qd.qd2 = e.raw(m.qd[b][1], kQd, 17);
        qd.qd3 = e.raw(m.qd[b][2], kQd, 17);
        qd.alive = alive;
        dualarm_vdc_jqd_a_pack(f[2].d, &qd, 8);
        f[3].id = kBase[b] + kWrist;
        dualarm_vdc_wrist_a_t wr{};
        wr.fx = int16_t(e.raw(m.wrench[b][0], kF, 16));
        wr.fy = int16_t(e.raw(m.wrench[b][1], kF, 16));
        wr.mz = int16_t(e.raw(m.wrench[b][5], kM, 16));
        wr.alive = alive;
        dualarm_vdc_wrist_a_pack(f[3].d, &wr, 8);
        for (int i = 0; i < 4; ++i) seal(f[i]);
    }
}

// What the controller decodes from the frames of a cycle (the quantised state).
// TAU_A and TAU_B of the state s: the torques the plant applied over the last period, sent before the cycle's
// other frames when they are not the command of w - 1 (AppliedAge != 0), and in every resend (the controller did
// not answer: it may be a new one, which knows no command of its own); 2 frames, or none (0).
int tau_frames(Encoder &e, const WireState &s, bool resend, Frame out[2]) {
    if (!s.tau_known || (!resend && s.applied == s.w - 1) || (resend && s.w == 0)) return 0;
    const double (&tau)[DP_NARMS][DP_MAX_DOF] = s.tau;
    const int64_t w = s.w;
    for (int b = 0; b < 2; ++b) {
        out[b] = Frame{};
        out[b].bus = b;
        out[b].id = kBase[b] + kTauApplied;
        dualarm_vdc_tau_a_t t{};
        t.tau1 = int16_t(e.raw(tau[b][0], kTau, 16));
        t.tau2 = int16_t(e.raw(tau[b][1], kTau, 16));
        t.tau3 = int16_t(e.raw(tau[b][2], kTau, 16));
        t.alive = uint8_t(w & 0xF);
        dualarm_vdc_tau_a_pack(out[b].d, &t, 8);
        seal(out[b]);
    }
    return 2;
}

void as_seen(const Frame f[8], dp_meas_t &m) {
    std::memset(&m, 0, sizeof m);
    for (int i = 0; i < 8; ++i) {
        const int b = f[i].bus;
        const uint32_t off = f[i].id - kBase[b];
        if (off == kSync && b == 0) {
            dualarm_vdc_sync_a_t s;
            dualarm_vdc_sync_a_unpack(&s, f[i].d, 8);
            m.f_contact = sna(s.contact_force, 16, kF);
        } else if (off == kJq) {
            dualarm_vdc_jq_a_t q;
            dualarm_vdc_jq_a_unpack(&q, f[i].d, 8);
            m.q[b][0] = sna(q.q1, 17, kQ);
            m.q[b][1] = sna(q.q2, 17, kQ);
            m.q[b][2] = sna(q.q3, 17, kQ);
        } else if (off == kJqd) {
            dualarm_vdc_jqd_a_t q;
            dualarm_vdc_jqd_a_unpack(&q, f[i].d, 8);
            m.qd[b][0] = sna(q.qd1, 17, kQd);
            m.qd[b][1] = sna(q.qd2, 17, kQd);
            m.qd[b][2] = sna(q.qd3, 17, kQd);
        } else if (off == kWrist) {
            dualarm_vdc_wrist_a_t w;
            dualarm_vdc_wrist_a_unpack(&w, f[i].d, 8);
            m.wrench[b][0] = sna(w.fx, 16, kF);
            m.wrench[b][1] = sna(w.fy, 16, kF);
            m.wrench[b][5] = sna(w.mz, 16, kM);
        }
    }
}

int split(const std::string &s, std::string out[2]) {
    const size_t c = s.find(',');
    if (c == std::string::npos) return 1;
    out[0] = s.substr(0, c);
    out[1] = s.substr(c + 1);
    return 2;
}

class CanTransport final : public Transport {
public:
    CanTransport(LogRing &log, const LinkOpts &o, int64_t *sat, int64_t *sna_n) : Transport(log, o) {
        enc_.saturated = sat;
        enc_.not_available = sna_n;
    }
    ~CanTransport() override { close(); }
    const char *name() const override { return "can"; }

    bool open(std::string &err) override { return attach(err, o_.open_timeout_ns); }
    bool try_open(std::string &err) override { return attach(err, 0); }
    bool attach(std::string &err, int64_t timeout_ns) {
        std::string ch[2];
        if (split(o_.can_channels, ch) != 2) {
            err = "--can-channels needs two channels, bus a and bus b (e.g. can0,can1)";
            return false;
        }
        for (int b = 0; b < 2; ++b) {
            if (o_.can_interface == "slcan") {
                auto p = std::make_unique<SlcanPort>();
                // the controller process creates its links as it starts: wait for them
                const int64_t t_end = mono_ns() + timeout_ns;
                std::string e;
                while (!p->open(ch[b], e)) {
                    if (mono_ns() > t_end) {
                        err = e;
                        return false;
                    }
                    timespec ts{0, 5000000};
                    nanosleep(&ts, nullptr);
                    p = std::make_unique<SlcanPort>();
                }
                port_[b] = std::move(p);
            } else if (o_.can_interface == "socketcan") {
                auto p = std::make_unique<SocketCanPort>();
                if (!p->open(ch[b], err)) return false;
                port_[b] = std::move(p);
            } else {
                err = "unknown --can-interface " + o_.can_interface + " (slcan or socketcan)";
                return false;
            }
        }
        ch_can_ = o_.prefix + "CAN";
        ch_state_ = o_.prefix + "STATE";
        ch_cmd_ = o_.prefix + "COMMAND";
        return true;
    }
    void close() override {
        port_[0].reset();
        port_[1].reset();
    }

    void send_state(const WireState &s, Fault f, bool lost) override {
        Frame fr[8];
        state_frames(enc_, s.w, s.m, s.applied, fr);
        n_tau_ = tau_frames(enc_, s, false, tau_);
        state_ = s;
        std::memcpy(last_, fr, sizeof fr);
        std::memcpy(hist_[size_t(s.k % kHist)], fr, sizeof fr);
        hist_k_[size_t(s.k % kHist)] = s.k;
        w_ = s.w;
        utime_ = s.utime;
        have_[0] = have_[1] = false;
        status_ok_ = false;
        mode_nonzero_ = false;
        // the state as the controller decodes it, logged once per cycle
        dp_meas_t seen;
        as_seen(fr, seen);
        dualarm::plant_state_t ps{};
        ps.utime = s.utime;
        ps.cycle = s.w;
        ps.n_dof = 3;
        for (int a = 0; a < 2; ++a) {
            for (int i = 0; i < 3; ++i) {
                ps.q[a][i] = float(seen.q[a][i]);
                ps.qd[a][i] = float(seen.qd[a][i]);
            }
            for (int i = 0; i < 6; ++i) ps.wrench[a][i] = float(seen.wrench[a][i]);
        }
        ps.f_contact = float(seen.f_contact);
        log_.write_msg(now_us(), ch_state_, ps);
        const int lost_i = lost ? int(s.k % 8) : -1;   // --loss: one frame of the set, in turn
        for (int i = 0; i < n_tau_; ++i) tx(tau_[i], true);
        for (int i = 0; i < 8; ++i) {
            Frame x = fr[i];
            if (i == lost_i || (f == Fault::Drop && i == 2)) {
                tx(x, false);                              // lost on the bus
            } else if (f == Fault::Truncate && i == 0) {
                x.dlc = 6;                                 // a short frame (DLC 6)
                tx(x, true);
            } else if (f == Fault::Corrupt && i == 1) {
                x.d[0] ^= 0x04;                            // a bit flipped: the CRC fails
                tx(x, true);
            } else if (f == Fault::Stale && i == 3) {      // a frame of an older cycle first
                const int64_t old = s.k >= 5 ? s.k - 5 : 0;
                Frame o = hist_k_[size_t(old % kHist)] == old ? hist_[size_t(old % kHist)][3] : x;
                tx(o, true);
                tx(x, true);
            } else if (f == Fault::Duplicate) {
                tx(x, true);
                tx(x, true);
            } else {
                tx(x, true);
            }
        }
    }
    void resend() override {
        n_tau_ = tau_frames(enc_, state_, true, tau_);   // the whole set again, with the torques applied
        for (int i = 0; i < n_tau_; ++i) tx(tau_[i], true);
        for (int i = 0; i < 8; ++i) tx(last_[i], true);
    }
    void send_raw(int bus, uint32_t id, const uint8_t *d, int dlc) override {
        Frame f;
        f.bus = bus;
        f.id = id;
        f.dlc = uint8_t(dlc);
        std::memcpy(f.d, d, size_t(dlc));
        tx(f, true);
    }

    bool wait(int64_t w, int64_t deadline_ns, bool need_status) override {
        if (waiting_for_ != w) {
            waiting_for_ = w;
            Transport::got_ = false;
        }
        for (;;) {
            if (complete(need_status)) break;
            const int64_t left = deadline_ns - mono_ns();
            if (left <= 0) return false;
            receive(left);
        }
        if (!Transport::got_) {
            Command c = cmd_;
            c.cycle = w;
            c.rx_ns = rx_ns_;
            on_command(c);
            // the answer as a COMMAND event: torques from the frames, status from STATUS_A when it came
            dualarm::command_t cm{};
            cm.utime = utime_;
            cm.cycle = w;
            for (int a = 0; a < 2; ++a)
                for (int i = 0; i < 3; ++i) cm.tau[a][i] = float(c.tau[a][i]);
            cm.status = c.status;
            cm.flags = c.flags;
            cm.bad_index = c.bad_index;
            log_.write_msg(now_us(), ch_cmd_, cm);
        }
        return true;
    }
    void pump(int64_t t_ns) override {
        for (int64_t left; (left = t_ns - mono_ns()) > 0;) receive(left);
    }
    void report(Json &j) const override {
        j.s("interface", o_.can_interface).s("channels", o_.can_channels);
        j.i("rejected_by_host", rejected_host_).i("frames_unparsed", unparsed_).i("late_command_frames", late_frames_);
        j.i("parameter_path_frames_received", param_frames_);
        j.i("frames_bus_a", count_[0]).i("frames_bus_b", count_[1]);
        int64_t dropped = 0;
        for (const auto &pt : port_) dropped += pt ? pt->tx_dropped() : 0;
        j.i("frames_lost_peer_not_reading", dropped);
    }
    int64_t count_[2] = {0, 0};

private:
    static constexpr int64_t kHist = 8;
    bool complete(bool need_status) const {
        if (!have_[0] || !have_[1]) return false;
        const bool due = (w_ % 10) == 0 || mode_nonzero_;
        return !need_status || !due || status_ok_;
    }
    void tx(const Frame &f, bool deliver) {
        log_frame(f, 0);
        ++count_[f.bus];
        ++tx_messages;
        if (deliver && port_[f.bus]) port_[f.bus]->send(f.id, f.d, f.dlc);
    }
    void log_frame(const Frame &f, int dir) {
        dualarm::can_frame_t m{};
        m.utime = now_us();
        m.cycle = k_;
        m.bus = int8_t(f.bus);
        m.direction = int8_t(dir);
        m.id = int32_t(f.id);
        m.dlc = int8_t(f.dlc);
        std::memcpy(m.data, f.d, 8);   // the dlc says how many bytes were on the wire
        log_.write_msg(m.utime, ch_can_, m);
    }
    void receive(int64_t left_ns) {
        pollfd p[2];
        for (int b = 0; b < 2; ++b) p[b] = pollfd{port_[b] ? port_[b]->fd() : -1, POLLIN, 0};
        // spin a while first (lockstep): a thread asleep in ppoll wakes tens of microseconds late
        const int64_t spin = o_.spin_ns < left_ns ? o_.spin_ns : left_ns;
        const int64_t t_spin = mono_ns() + spin;
        timespec zero{0, 0};
        int r = 0;
        while ((r = ppoll(p, 2, &zero, nullptr)) == 0 && mono_ns() < t_spin) {
        }
        if (r == 0) {
            left_ns -= spin;
            if (left_ns <= 0) return;
            timespec ts{time_t(left_ns / 1000000000LL), long(left_ns % 1000000000LL)};
            if (ppoll(p, 2, &ts, nullptr) <= 0) return;
        }
        for (int b = 0; b < 2; ++b) {
            if (!(p[b].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            rx_.clear();
            unparsed_ += port_[b]->read(rx_, b);
            for (const Frame &f : rx_) on_frame(f);
        }
    }
    void on_frame(const Frame &f) {
        log_frame(f, 1);
        ++count_[f.bus];
        ++rx_messages;
        if (f.id >= kParamFirst && f.id <= kParamLast) {   // the parameter path's answers: logged, not the loop's
            ++param_frames_;
            return;
        }
        if (f.dlc != 8 || can_crc8(f.id, f.d) != f.d[7]) {
            ++rejected_host_;
            return;
        }
        const int alive = alive_of(f.d);
        if (f.id == kStatus) {
            dualarm_vdc_status_a_t s;
            dualarm_vdc_status_a_unpack(&s, f.d, 8);
            if (int64_t(s.cycle) == (w_ & 0xFFFF)) {
                status_ok_ = true;
                cmd_.status = s.status;
                cmd_.flags = s.flags;
                cmd_.bad_index = s.bad_index;
            }
            return;
        }
        const int b = f.bus;
        if (f.id != kBase[b] + kCmd) return;
        last_rx_ns = mono_ns();   // the controller is answering, this cycle or an older copy
        dualarm_vdc_cmd_a_t c;
        dualarm_vdc_cmd_a_unpack(&c, f.d, 8);
        if (alive != int(w_ & 0xF)) {
            if (!have_[0] && !have_[1]) ++late_frames_;
            return;
        }
        if (have_[b]) return;   // a repeated answer
        if (!have_[0] && !have_[1]) {
            cmd_ = Command{};
            cmd_.status = 0;
            cmd_.bad_index = -1;
        }
        cmd_.tau[b][0] = double(c.tau1) * kTau;
        cmd_.tau[b][1] = double(c.tau2) * kTau;
        cmd_.tau[b][2] = double(c.tau3) * kTau;
        if (c.mode != 0) mode_nonzero_ = true;
        have_[b] = true;
        rx_ns_ = mono_ns();
    }

    Encoder enc_{};
    std::unique_ptr<Port> port_[2];
    std::string ch_can_, ch_state_, ch_cmd_;
    Frame last_[8], hist_[kHist][8];
    Frame tau_[2];   // the last set's TAU frames (n_tau_ of them: 0 or 2)
    int n_tau_ = 0;
    WireState state_;   // the last state sent (its TAU frames for a resend)
    int64_t hist_k_[kHist] = {-1, -1, -1, -1, -1, -1, -1, -1};
    std::vector<Frame> rx_;
    int64_t w_ = -1, utime_ = 0, rx_ns_ = 0;
    bool have_[2] = {false, false}, status_ok_ = false, mode_nonzero_ = false;
    Command cmd_;
    int64_t rejected_host_ = 0, unparsed_ = 0, late_frames_ = 0, param_frames_ = 0;
    static constexpr uint32_t kParamFirst = 0x7E0, kParamLast = 0x7E4;   // PARAM_DATA ... PARAM_MAINT (the DBC)
};

}  // namespace

Transport *make_can_transport(LogRing &log, const LinkOpts &o, int64_t *saturated, int64_t *not_available) {
    return new CanTransport(log, o, saturated, not_available);
}

}  // namespace dp
