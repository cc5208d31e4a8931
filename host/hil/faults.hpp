// The fault grammar of docs/hil.md: --fault KIND@CYCLE[:ARG], --loss RATE,
// --random-faults RATE. Every kind is implemented on both transports or
// refused on the command line with the reason (kind_refused).
#pragma once
#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace dp {

enum class Fault {
    None,
    Drop,          // the state (LCM) / one frame of the set (CAN) is lost on the wire
    Duplicate,     // the state / every frame is sent twice
    Stale,         // an old state (k-3) / an old frame (k-5) arrives before the right one
    Truncate,      // the state loses its last 7 bytes / a frame goes out with DLC 6
    Corrupt,       // a bit flipped: in the fingerprint (LCM) / in a data byte, CRC fails (CAN)
    Overlong,      // 4 bytes too many (LCM only: a classic CAN frame holds at most 8)
    Nan,           // q[a][1] reads NaN (LCM: NaN in the message; CAN: signal-not-available)
    Pause,         // the plant stops for ARG ms (default 300) before it sends
    Delay,         // the state leaves ARG ms late (default 20)
    Restart,       // the controller process is killed and started again after ARG ms (default 300)
    Spike,         // arm a's wrist f_x reads ARG N too much for one cycle (default 300)
    Freeze,        // every sensor holds this cycle's reading for ARG cycles (default 200)
    Bias,          // the contact-force sensor reads ARG N too much from now on
    PlantRestart,  // the plant starts over: initial state, wire cycle counter 0
    Stall,         // ARG cycles (default 20) go by on the held command with no state sent; then the next state
    StallBurst,    // the same, then the held-back states arrive all at once before the next one
    Drift,         // the contact-force sensor's bias grows by ARG N/s from now on (default 10)
    Hold,          // the drive holds the command it has for ARG cycles (default 20): every state goes out and is
                   // answered, but the answers come too late to be applied (late commands, no state lost)
    Sigstop,       // the controller process itself is stopped (SIGSTOP) for ARG ms of wall time (default 200),
                   // then continued (SIGCONT); the plant's clock runs on: a real stall, not a model of one
};

struct FaultAt {
    Fault kind = Fault::None;
    double arg = 0.0;
    bool has_arg = false;
};

const char *fault_name(Fault f);
bool fault_from_name(const std::string &s, Fault *f);
// All kinds, in the order of docs/hil.md.
const std::vector<Fault> &all_faults();
// The kinds --random-faults draws from on a transport.
std::vector<Fault> random_kinds(const std::string &transport);
// Why a kind cannot run on this transport / set-up (empty: it can).
// knows_pid: --stop-pid names a controller process that this host did not start (sigstop may stop it)
std::string kind_refused(Fault f, const std::string &transport, bool owns_controller, bool knows_pid = false);
bool takes_arg(Fault f);   // KIND@CYCLE:ARG allowed (a duration, a count or a force)

class FaultPlan {
public:
    // Parse "KIND@CYCLE[:ARG]"; false with a message on a bad spec.
    bool add(const std::string &spec, std::string &err);
    void set_random(double rate, const std::string &transport, uint64_t seed);
    void set_loss(double rate, uint64_t seed);
    // The fault of cycle k (scheduled first, then a random one). Counts what it injects.
    FaultAt at(int64_t k);
    // Whether the state of this cycle is lost by --loss (draws once per call).
    bool lost();
    const std::map<int64_t, FaultAt> &scheduled() const { return sched_; }
    std::map<std::string, int64_t> injected;      // by kind, scheduled and random
    std::map<std::string, int64_t> injected_random;
    int64_t lost_count = 0;

private:
    std::map<int64_t, FaultAt> sched_;
    double rate_ = 0.0, loss_ = 0.0;
    std::vector<Fault> kinds_;
    std::mt19937_64 rng_{1}, loss_rng_{2};
};

}  // namespace dp
