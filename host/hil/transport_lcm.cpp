// LCM transport: UDP multicast, the lcm-gen C++ types.
// Publishes <prefix>STATE through liblcm; receives <prefix>COMMAND, DIAG and
// LINK. Every message sent or received goes into the log as it happens,
// broken ones too.
//
// Receiving: by default the cycle thread reads LCM's UDP packets itself
// (--lcm-rx direct): a socket joined to the group, LCM's short-message
// format (LC02: magic, sequence number, channel, NUL, payload), no other
// thread. liblcm's own receive path (--lcm-rx liblcm) hands every packet
// from a receive thread to the caller through a pipe, which costs two thread
// wake-ups per message; at 1 kHz with three answers per cycle those were the
// largest share of a lockstep round trip here. Fragmented messages (LC03,
// above 64 kB) are not needed by any of our types and are counted as
// undecodable.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <lcm/lcm.h>

#include "dualarm/command_t.hpp"
#include "dualarm/link_status_t.hpp"
#include "dualarm/plant_state_t.hpp"
#include "rt.hpp"
#include "transport.hpp"

namespace dp {

int64_t now_us() { return mono_ns() / 1000; }

void Transport::on_command(const Command &c) {
    if (c.cycle > newest.cycle || newest.cycle < 0) newest = c;
    if (c.rx_ns > last_rx_ns) last_rx_ns = c.rx_ns;
    if (c.cycle == waiting_for_ && !got_) {
        answer = c;
        got_ = true;
    } else if (c.cycle > highest_seen_ && c.cycle < waiting_for_) {
        ++late_commands;   // the first answer to a cycle whose deadline has passed
    }
    if (c.cycle > highest_seen_) highest_seen_ = c.cycle;
}

namespace {

class LcmTransport final : public Transport {
public:
    LcmTransport(LogRing &log, const LinkOpts &o) : Transport(log, o) {}
    ~LcmTransport() override { close(); }
    const char *name() const override { return "lcm"; }

    bool open(std::string &err) override {
        if (lc_) return true;
        lc_ = lcm_create(o_.lcm_url.c_str());
        if (!lc_) {
            err = "cannot open LCM at " + o_.lcm_url;
            return false;
        }
        in_ = lc_;
        if (!o_.lcm_url_in.empty() && o_.lcm_url_in != o_.lcm_url) {
            in_ = lcm_create(o_.lcm_url_in.c_str());
            if (!in_) {
                err = "cannot open LCM at " + o_.lcm_url_in;
                return false;
            }
        }
        ch_state_ = o_.prefix + "STATE";
        if (o_.lcm_rx == "direct") return open_socket(o_.lcm_url_in.empty() ? o_.lcm_url : o_.lcm_url_in, err);
        if (o_.lcm_rx != "liblcm") {
            err = "--lcm-rx " + o_.lcm_rx + ": direct or liblcm";
            return false;
        }
        for (const char *s : {"COMMAND", "DIAG", "LINK"}) lcm_subscribe(in_, (o_.prefix + s).c_str(), &on_msg, this);
        return true;
    }
    void close() override {
        if (sock_ >= 0) ::close(sock_);
        sock_ = -1;
        if (in_ && in_ != lc_) lcm_destroy(in_);
        if (lc_) lcm_destroy(lc_);
        lc_ = in_ = nullptr;
    }

    void send_state(const WireState &s, Fault f, bool lost) override {
        dualarm::plant_state_t ps{};
        ps.utime = s.utime;
        ps.cycle = s.w;
        ps.n_dof = static_cast<int8_t>(s.n_dof);
        for (int a = 0; a < DP_NARMS; ++a) {
            for (int i = 0; i < DP_MAX_DOF; ++i) {
                ps.q[a][i] = static_cast<float>(s.m.q[a][i]);
                ps.qd[a][i] = static_cast<float>(s.m.qd[a][i]);
            }
            for (int i = 0; i < 6; ++i) ps.wrench[a][i] = static_cast<float>(s.m.wrench[a][i]);
        }
        ps.f_contact = static_cast<float>(s.m.f_contact);
        ps.applied_cycle = s.applied;
        for (int a = 0; a < DP_NARMS; ++a)
            for (int i = 0; i < DP_MAX_DOF; ++i) ps.tau_applied[a][i] = s.tau_known ? static_cast<float>(s.tau[a][i]) : 0.0f;
        const int n = ps.getEncodedSize();
        std::vector<uint8_t> &cur = hist_[size_t(s.k % kHist)];
        cur.resize(size_t(n));
        ps.encode(cur.data(), 0, n);
        hist_k_[size_t(s.k % kHist)] = s.k;
        last_ = cur;
        if (lost || f == Fault::Drop) {      // lost on the wire: sent (logged), never delivered
            log_.write(now_us(), ch_state_, cur.data(), uint32_t(cur.size()));
            return;
        }
        switch (f) {
        case Fault::Duplicate:
            pub(cur);
            pub(cur);
            break;
        case Fault::Stale: {                 // an old state (k - 3) arrives late, then the right one
            const int64_t old = s.k >= 3 ? s.k - 3 : 0;
            const auto &h = hist_[size_t(old % kHist)];
            pub(hist_k_[size_t(old % kHist)] == old ? h : cur);
            pub(cur);
            break;
        }
        case Fault::Truncate:
            pub(std::vector<uint8_t>(cur.begin(), cur.end() - 7));
            break;
        case Fault::Corrupt: {               // a bit flipped in the fingerprint
            std::vector<uint8_t> b = cur;
            b[0] ^= 0x10;
            pub(b);
            break;
        }
        case Fault::Overlong: {
            std::vector<uint8_t> b = cur;
            b.insert(b.end(), 4, 0);
            pub(b);
            break;
        }
        default:
            pub(cur);
        }
    }
    void resend() override { pub(last_); }

    bool wait(int64_t w, int64_t deadline_ns, bool) override {
        if (waiting_for_ != w) {
            waiting_for_ = w;
            got_ = false;
        }
        while (!got_) {
            const int64_t left = deadline_ns - mono_ns();
            if (left <= 0) break;
            receive(left);
        }
        return got_;
    }
    void pump(int64_t t_ns) override {
        for (int64_t left; (left = t_ns - mono_ns()) > 0;) receive(left);
    }

    void report(Json &j) const override {
        j.s("lcm_rx", o_.lcm_rx).s("lcm_url", o_.lcm_url).s("lcm_url_in", o_.lcm_url_in.empty() ? o_.lcm_url : o_.lcm_url_in);
        Json r;
        if (have_link_) {
            j.i("rejected", link_.rx_bad_decode + link_.rx_bad_dof + link_.rx_stale + link_.rx_bad_frame);
            r.i("decode", link_.rx_bad_decode).i("n_dof", link_.rx_bad_dof).i("stale_or_repeated", link_.rx_stale)
                .i("frame", link_.rx_bad_frame);
            j.obj("rejected_by_reason", r);
            j.i("controller_faults", link_.ctrl_faults).i("timeouts", link_.timeouts)
                .i("controller_restarts", link_.restarts).i("controller_cycle_ns_max", link_.cycle_ns_max);
        } else {
            j.raw("rejected", "null").raw("rejected_by_reason", "null").raw("controller_faults", "null")
                .raw("timeouts", "null");
        }
    }

private:
    static constexpr int64_t kHist = 8;
    void pub(const std::vector<uint8_t> &b) {
        lcm_publish(lc_, ch_state_.c_str(), b.data(), unsigned(b.size()));
        log_.write(now_us(), ch_state_, b.data(), uint32_t(b.size()));
        ++tx_messages;
    }
    void receive(int64_t left_ns) {
        if (sock_ >= 0) {
            receive_direct(left_ns);
            return;
        }
        pollfd p{lcm_get_fileno(in_), POLLIN, 0};
        // spin a while first: a thread asleep in ppoll wakes tens of microseconds after its message
        const int64_t spin = o_.spin_ns < left_ns ? o_.spin_ns : left_ns;
        const int64_t t_spin = mono_ns() + spin;
        timespec zero{0, 0};
        while (mono_ns() < t_spin) {
            if (ppoll(&p, 1, &zero, nullptr) > 0 && (p.revents & POLLIN)) {
                lcm_handle(in_);
                return;
            }
        }
        left_ns -= spin;
        if (left_ns <= 0) return;
        timespec ts{time_t(left_ns / 1000000000LL), long(left_ns % 1000000000LL)};
        if (ppoll(&p, 1, &ts, nullptr) > 0 && (p.revents & POLLIN)) lcm_handle(in_);
    }
    // "udpm://A.B.C.D:PORT?..." -> a socket bound to the group's port, joined to the group
    bool open_socket(const std::string &url, std::string &err) {
        const size_t a = url.find("://"), c = url.find(':', a + 3), q = url.find('?');
        if (url.compare(0, 4, "udpm") != 0 || a == std::string::npos || c == std::string::npos) {
            err = "--lcm-rx direct needs a udpm://GROUP:PORT URL, not " + url;
            return false;
        }
        const std::string host = url.substr(a + 3, c - a - 3);
        const int port = std::atoi(url.substr(c + 1, q == std::string::npos ? std::string::npos : q - c - 1).c_str());
        in_addr group{};
        if (inet_pton(AF_INET, host.c_str(), &group) != 1 || port <= 0 || port > 65535) {
            err = "bad LCM URL " + url;
            return false;
        }
        sock_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
        int one = 1, rcvbuf = 4 << 20;
        setsockopt(sock_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        setsockopt(sock_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
        sockaddr_in addr{};
        addr.sin_family = AF_INET;
        addr.sin_addr = group;
        addr.sin_port = htons(uint16_t(port));
        ip_mreq mreq{};
        mreq.imr_multiaddr = group;
        mreq.imr_interface.s_addr = htonl(INADDR_ANY);
        if (sock_ < 0 || bind(sock_, reinterpret_cast<sockaddr *>(&addr), sizeof addr) != 0 ||
            setsockopt(sock_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) {
            err = "cannot join the LCM group " + host + ":" + std::to_string(port) + ": " + std::strerror(errno);
            return false;
        }
        pkt_.resize(65536);
        return true;
    }
    void receive_direct(int64_t left_ns) {
        // spin a while first (lockstep): a thread asleep in ppoll wakes tens of microseconds after its packet
        const int64_t spin = o_.spin_ns < left_ns ? o_.spin_ns : left_ns;
        const int64_t t_spin = mono_ns() + spin;
        for (;;) {
            const ssize_t n = ::recv(sock_, pkt_.data(), pkt_.size() - 1, MSG_DONTWAIT);
            if (n >= 0) {
                packet(size_t(n));
                while (true) {   // and whatever else is there
                    const ssize_t m = ::recv(sock_, pkt_.data(), pkt_.size() - 1, MSG_DONTWAIT);
                    if (m < 0) return;
                    packet(size_t(m));
                }
            }
            if (mono_ns() >= t_spin) break;
        }
        left_ns -= spin;
        if (left_ns <= 0) return;
        pollfd p{sock_, POLLIN, 0};
        timespec ts{time_t(left_ns / 1000000000LL), long(left_ns % 1000000000LL)};
        if (ppoll(&p, 1, &ts, nullptr) > 0 && (p.revents & POLLIN)) receive_direct(0);
    }
    void packet(size_t n) {
        const uint8_t *b = pkt_.data();
        const uint32_t magic = n >= 8 ? (uint32_t(b[0]) << 24 | uint32_t(b[1]) << 16 | uint32_t(b[2]) << 8 | b[3]) : 0;
        const void *nul = n > 8 ? std::memchr(b + 8, 0, n - 8) : nullptr;
        if (magic != 0x4c433032u || nul == nullptr) {   // "LC02" with a channel; LC03 (fragments) or junk
            ++rx_undecodable;
            return;
        }
        const char *ch = reinterpret_cast<const char *>(b + 8);
        const size_t off = size_t(static_cast<const uint8_t *>(nul) - b) + 1;
        if (std::strncmp(ch, o_.prefix.c_str(), o_.prefix.size()) != 0) return;   // not ours
        const std::string suffix = ch + o_.prefix.size();
        if (suffix != "COMMAND" && suffix != "DIAG" && suffix != "LINK") return;
        dispatch(ch, b + off, uint32_t(n - off));
    }
    static void on_msg(const lcm_recv_buf_t *rb, const char *channel, void *user) {
        static_cast<LcmTransport *>(user)->dispatch(channel, rb->data, rb->data_size);
    }
    void dispatch(const char *channel, const void *data, uint32_t size) {
        LcmTransport *x = this;
        const int64_t t = mono_ns();
        x->log_.write(t / 1000, channel, data, size);
        ++x->rx_messages;
        const std::string ch(channel);
        const std::string suffix = ch.substr(x->o_.prefix.size());
        const int n = int(size);

        if (suffix == "COMMAND") {
            dualarm::command_t c;
            if (c.decode(data, 0, n) != n) {
                ++x->rx_undecodable;
                return;
            }
            Command cm;
            cm.cycle = c.cycle;
            for (int a = 0; a < DP_NARMS; ++a)
                for (int i = 0; i < DP_MAX_DOF; ++i) cm.tau[a][i] = double(c.tau[a][i]);
            cm.status = c.status;
            cm.flags = c.flags;
            cm.bad_index = c.bad_index;
            cm.rx_ns = t;
            x->on_command(cm);
        } else if (suffix == "LINK") {
            dualarm::link_status_t l;
            if (l.decode(data, 0, n) == n) {
                x->link_ = l;
                x->have_link_ = true;
            } else {
                ++x->rx_undecodable;
            }
        }
    }

    lcm_t *lc_ = nullptr;   // publishes the states
    lcm_t *in_ = nullptr;   // receives (lc_, or a second group) with --lcm-rx liblcm
    int sock_ = -1;         // receives with --lcm-rx direct
    std::vector<uint8_t> pkt_;
    std::string ch_state_;
    std::vector<uint8_t> hist_[kHist], last_;
    int64_t hist_k_[kHist] = {-1, -1, -1, -1, -1, -1, -1, -1};
    dualarm::link_status_t link_{};
    bool have_link_ = false;
};

}  // namespace

Transport *make_lcm_transport(LogRing &log, const LinkOpts &o) { return new LcmTransport(log, o); }

}  // namespace dp
