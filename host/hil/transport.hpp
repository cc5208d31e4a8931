// The link between the plant host and the controller. One interface, two
// transports (LCM, CAN); the run skeleton (dp_hil.cpp) is the same for both.
#pragma once
#include <cstdint>
#include <string>

#include "dp_plant.h"
#include "faults.hpp"
#include "json.hpp"
#include "log_ring.hpp"

namespace dp {

struct Command {
    int64_t cycle = -1;              // the wire cycle this answers
    double tau[DP_NARMS][DP_MAX_DOF] = {};
    int32_t status = 0, flags = 0, bad_index = -1;
    int64_t rx_ns = 0;               // when it arrived (CLOCK_MONOTONIC)
};

// One cycle's state as the plant host puts it on the wire.
struct WireState {
    int64_t k = 0;                   // host cycle (the log's cycle of TRUTH)
    int64_t w = 0;                   // the cycle counter on the wire (k, or k - offset after a plant restart)
    int64_t utime = 0;               // w dt [us]
    int32_t n_dof = 3;
    int64_t applied = -1;            // the wire cycle of the command applied over the last period (-1: none, not known)
    bool tau_known = false;          // the plant reports what it applies (applied, tau): off with --no-applied-cycle
    double tau[DP_NARMS][DP_MAX_DOF]{};   // the torque applied over the last period [N m] (the drive's readback; 0
                                          // before the first command)
    dp_meas_t m{};
};

struct LinkOpts {
    std::string prefix = "DUALARM_";
    std::string lcm_url;                   // the states go out here
    std::string lcm_rx = "direct";          // direct: the cycle thread reads the UDP packets; liblcm: lcm_handle
    std::string lcm_url_in;                // commands, DIAG, LINK come in here (empty: lcm_url)
    std::string can_interface = "slcan";   // slcan | socketcan
    std::string can_channels;              // slcan: two paths (DIR/can0,DIR/can1); socketcan: can0,can1
    int64_t open_timeout_ns = 5000000000LL;
    int64_t spin_ns = 0;                   // poll without sleeping this long before blocking (lockstep)
};

class Transport {
public:
    explicit Transport(LogRing &log, const LinkOpts &o) : log_(log), o_(o) {}
    virtual ~Transport() = default;
    virtual const char *name() const = 0;
    // Attach to the controller's link (again after a restart of the controller).
    virtual bool open(std::string &err) = 0;
    // One attempt to attach, without waiting for a controller that is still starting (true: attached).
    virtual bool try_open(std::string &err) { return open(err); }
    virtual void close() = 0;
    // Encode and send cycle s with the wire fault f (Fault::None: intact); lost: sent (logged) but not delivered.
    virtual void send_state(const WireState &s, Fault f, bool lost) = 0;
    // The last state again, intact (lockstep: nothing came back in time).
    virtual void resend() = 0;
    // Receive until the answer to wire cycle w is complete (true) or deadline_ns passes (false).
    // need_status (CAN lockstep): wait for STATUS_A too where the controller sends one.
    virtual bool wait(int64_t w, int64_t deadline_ns, bool need_status) = 0;
    // Receive and log whatever comes until t_ns.
    virtual void pump(int64_t t_ns) = 0;
    // A frame of another node on the bus (CAN only: --inject), sent and logged as it is.
    virtual void send_raw(int bus, uint32_t id, const uint8_t *d, int dlc) {
        (void)bus, (void)id, (void)d, (void)dlc;
    }
    // Transport-specific figures for transport.json.
    virtual void report(Json &j) const = 0;
    // The host cycle frames and messages are logged under (CAN).
    void set_cycle(int64_t k) { k_ = k; }

    Command answer;       // the answer of the cycle last waited for
    Command newest;       // the newest command received, of any cycle
    int64_t late_commands = 0;   // first answers to a cycle that came after that cycle's deadline
    int64_t last_rx_ns = 0;      // when the last command of any cycle arrived (CLOCK_MONOTONIC)
    int64_t rx_messages = 0, tx_messages = 0, rx_undecodable = 0;

protected:
    LogRing &log_;
    LinkOpts o_;
    int64_t k_ = 0;
    int64_t waiting_for_ = -1;   // the wire cycle wait() is after
    int64_t highest_seen_ = -1;  // the highest cycle any command answered
    bool got_ = false;
    void on_command(const Command &c);
};

Transport *make_lcm_transport(LogRing &log, const LinkOpts &o);
Transport *make_can_transport(LogRing &log, const LinkOpts &o, int64_t *saturated, int64_t *not_available);

int64_t now_us();   // the log's event clock: CLOCK_MONOTONIC [us], as the controller process stamps its own log

}  // namespace dp
