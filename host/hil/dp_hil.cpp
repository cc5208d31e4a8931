// dp_hil: the plant host of host-in-the-loop, in C++.
//
//   dp_hil --plant FILE --ctrl FILE --transport lcm|can --log FILE --report FILE
//          [--cycles N] [--dt S] [--realtime] [--faults ...] [-- CONTROLLER ARGV...]
//
// One run skeleton for every transport (docs/hil.md):
//   cycle k (wire counter w = k, or k - offset after a plant restart):
//     real time: sleep until the absolute deadline T_k = T_0 + k dt
//     1. read the sensors (once: the noise is drawn per cycle), apply sensor faults
//     2. send the state, with the cycle's wire fault
//     3. lockstep: wait for the answer of w, re-sending after --resend-ms without any answer;
//        real time: wait for it until T_{k+1}; if it has not come, that is a
//        deadline miss: counted, logged, and the newest command is held
//     4. log ground truth and setpoint of cycle k, integrate the plant over [t_k, t_k + dt]
// The log holds every message or frame sent or received, as it happens.
#include <fcntl.h>
#include <signal.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "dualarm/run_info_t.hpp"
#include "dualarm/ground_truth_t.hpp"
#include "dualarm/hil_event_t.hpp"
#include "dualarm/setpoint_t.hpp"
#include "dp_plant.h"
#include "faults.hpp"
#include "json.hpp"
#include "log_ring.hpp"
#include "log_msgs.hpp"
#include "rt.hpp"
#include "transport.hpp"
extern "C" {
#include "params_file.h"
#include "vdc/vdc.h"
}

using dp::copy_n;

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

struct Args {
    std::string plant, ctrl, transport = "lcm", log, report;
    int64_t cycles = 10000;
    double dt = 1e-3;
    bool realtime = false;
    double resend_ms = 20.0, give_up_s = 10.0;
    bool keep_waiting = false;
    int rt_priority = 80, cpu = -1;
    int64_t floor_cycles = 0;
    bool floor_load = false;               // the floor also with every other CPU busy (--floor-load)
    std::vector<std::string> faults;
    std::vector<std::pair<int64_t, std::string>> injects;   // --inject K:FILE: another node's frames at cycle K
    double loss = 0.0, random_faults = 0.0;
    uint64_t seed = 7;
    dp::LinkOpts link;
    std::string controller_log;
    std::vector<std::string> controller;   // argv of the controller process this host starts (may be empty)
    long stop_pid = 0;                     // a controller process this host did not start, for sigstop only (QEMU's)
    double spin_us = -1;                   // wait for an answer spinning this long before sleeping (-1: 100)
    double wake_early_us = 0;              // real time: sleep to this long before a deadline, then spin
    double start_wait_s = 0.2;             // LCM: time for a started controller to subscribe
    bool progress = false;
    bool applied_cycle = true;             // each state says whose command the plant applied (--no-applied-cycle: not)
};

void usage() {
    std::fprintf(stderr,
                 "usage: dp_hil --plant FILE --ctrl FILE --log FILE --report FILE [--transport lcm|can]\n"
                 "              [--cycles N] [--dt S] [--realtime] [--rt-priority P] [--cpu N] [--floor-cycles N] [--floor-load]\n"
                 "              [--resend-ms MS] [--give-up-s S] [--keep-waiting] [--spin-us US] [--wake-early-us US]\n"
                 "              [--fault KIND@CYCLE[:ARG]]... [--loss RATE] [--random-faults RATE] [--seed N]\n"
                 "              [--lcm-url URL] [--lcm-url-in URL] [--lcm-rx direct|liblcm] [--prefix P] [--can-interface slcan|socketcan] [--can-channels A,B]\n"
                 "              [--controller-log FILE] [--progress] [--no-applied-cycle] [--stop-pid PID] [--inject CYCLE:FILE]...\n"
                 "              [-- CONTROLLER ARGV...]\n");
}

bool parse(int argc, char **argv, Args &a, std::string &err) {
    for (int i = 1; i < argc; ++i) {
        const std::string k = argv[i];
        if (k == "--") {
            for (++i; i < argc; ++i) a.controller.emplace_back(argv[i]);
            break;
        }
        if (k == "--realtime") {
            a.realtime = true;
            continue;
        }
        if (k == "--keep-waiting") {
            a.keep_waiting = true;
            continue;
        }
        if (k == "--progress") {
            a.progress = true;
            continue;
        }
        if (k == "--floor-load") {
            a.floor_load = true;
            continue;
        }
        if (k == "--no-applied-cycle") {   // a drive that does not say which command it applied
            a.applied_cycle = false;
            continue;
        }
        if (i + 1 >= argc) {
            err = k + " needs a value";
            return false;
        }
        const std::string v = argv[++i];
        char *end = nullptr;
        auto num = [&](double lo, double hi) {
            const double x = std::strtod(v.c_str(), &end);
            if (v.empty() || *end != '\0' || !(x >= lo && x <= hi)) {
                err = k + " " + v + ": a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
                return std::nan("");
            }
            return x;
        };
        double x = 0;
        if (k == "--plant") a.plant = v;
        else if (k == "--ctrl") a.ctrl = v;
        else if (k == "--transport") a.transport = v;
        else if (k == "--log") a.log = v;
        else if (k == "--report") a.report = v;
        else if (k == "--controller-log") a.controller_log = v;
        else if (k == "--stop-pid") {
            if (std::isnan(x = num(1, 4194304))) return false;
            a.stop_pid = long(x);
        }
        else if (k == "--lcm-url") a.link.lcm_url = v;
        else if (k == "--lcm-url-in") a.link.lcm_url_in = v;
        else if (k == "--lcm-rx") a.link.lcm_rx = v;
        else if (k == "--prefix") a.link.prefix = v;
        else if (k == "--can-interface") a.link.can_interface = v;
        else if (k == "--can-channels") a.link.can_channels = v;
        else if (k == "--fault") a.faults.push_back(v);
        else if (k == "--inject") {
            const size_t c = v.find(':');
            char *e = nullptr;
            const long long kk = c == std::string::npos ? -1 : std::strtoll(v.substr(0, c).c_str(), &e, 10);
            if (c == std::string::npos || kk < 0 || *e != '\0' || c + 1 >= v.size()) {
                err = "--inject " + v + ": CYCLE:FILE (the file's slcan lines go onto bus a at that cycle)";
                return false;
            }
            a.injects.emplace_back(int64_t(kk), v.substr(c + 1));
        }
        else if (k == "--cycles") { if (std::isnan(x = num(1, 1e10))) return false; a.cycles = int64_t(x); }
        else if (k == "--dt") { if (std::isnan(x = num(1e-5, 0.01))) return false; a.dt = x; }
        else if (k == "--resend-ms") { if (std::isnan(x = num(0.1, 1e4))) return false; a.resend_ms = x; }
        else if (k == "--give-up-s") { if (std::isnan(x = num(0.01, 1e5))) return false; a.give_up_s = x; }
        else if (k == "--rt-priority") { if (std::isnan(x = num(0, 99))) return false; a.rt_priority = int(x); }
        else if (k == "--cpu") { if (std::isnan(x = num(-1, 1023))) return false; a.cpu = int(x); }
        else if (k == "--floor-cycles") { if (std::isnan(x = num(0, 1e9))) return false; a.floor_cycles = int64_t(x); }
        else if (k == "--loss") { if (std::isnan(x = num(0, 1))) return false; a.loss = x; }
        else if (k == "--random-faults") { if (std::isnan(x = num(0, 1))) return false; a.random_faults = x; }
        else if (k == "--seed") { if (std::isnan(x = num(0, 1e18))) return false; a.seed = uint64_t(x); }
        else if (k == "--wake-early-us") { if (std::isnan(x = num(0, 900))) return false; a.wake_early_us = x; }
        else if (k == "--spin-us") { if (std::isnan(x = num(0, 1e6))) return false; a.spin_us = x; }
        else if (k == "--start-wait-s") { if (std::isnan(x = num(0, 60))) return false; a.start_wait_s = x; }
        else {
            err = "unknown option " + k;
            return false;
        }
    }
    if (a.plant.empty() || a.ctrl.empty() || a.log.empty() || a.report.empty()) {
        err = "--plant, --ctrl, --log and --report are required";
        return false;
    }
    if (a.transport != "lcm" && a.transport != "can") {
        err = "--transport " + a.transport + ": lcm or can";
        return false;
    }
    if (a.link.lcm_url.empty()) a.link.lcm_url = "udpm://239.255.76.67:7667?ttl=0";
    // The cycle thread spins up to spin_us for an answer before it sleeps (in real time too: it has no
    // helper thread to starve, it reads its packets and frames itself; with --lcm-rx liblcm in real
    // time it must not spin, LCM's receive thread runs at its priority on its CPU).
    if (a.spin_us < 0) a.spin_us = 100.0;
    if (a.realtime && a.link.lcm_rx == "liblcm" && a.transport == "lcm") a.spin_us = 0.0;
    a.link.spin_ns = int64_t(a.spin_us * 1e3);
    if (!a.realtime) a.wake_early_us = 0;
    return true;
}

bool read_file(const std::string &path, std::vector<uint8_t> &out) {
    std::ifstream f(path, std::ios::binary);
    if (!f) return false;
    out.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    return true;
}

uint32_t rd32(const uint8_t *p) { return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24; }

// The plant's parameter file: "DPPP", version 1, payload size, 8, CRC-32, reserved; then dp_plant_params_t.
bool read_plant(const std::string &path, dp_plant_params_t &p, std::string &err) {
    std::vector<uint8_t> b;
    if (!read_file(path, b)) {
        err = "cannot read " + path;
        return false;
    }
    if (b.size() < 24 || std::memcmp(b.data(), "DPPP", 4) != 0 || rd32(b.data() + 4) != 1) {
        err = path + ": not a version-1 plant parameter file";
        return false;
    }
    if (rd32(b.data() + 8) != sizeof p || rd32(b.data() + 12) != 8 || b.size() != 24 + sizeof p) {
        err = path + ": holds " + std::to_string(rd32(b.data() + 8)) + " bytes; this build needs " +
              std::to_string(sizeof p);
        return false;
    }
    if (params_crc32(b.data() + 24, sizeof p) != rd32(b.data() + 16)) {
        err = path + ": CRC-32 mismatch";
        return false;
    }
    std::memcpy(&p, b.data() + 24, sizeof p);
    return true;
}

// The controller process this host starts (and restarts, for the restart fault).
struct Controller {
    std::vector<std::string> argv;
    std::string log;
    pid_t pid = -1;
    pid_t other = -1;   // a process this host did not start: only stopped and continued (sigstop), never killed
    int status = 0;
    bool start(std::string &err) {
        if (argv.empty()) return true;
        std::vector<char *> av;
        for (auto &s : argv) av.push_back(const_cast<char *>(s.c_str()));
        av.push_back(nullptr);
        const pid_t parent = getpid();
        pid = fork();
        if (pid < 0) {
            err = std::string("cannot start the controller: fork: ") + std::strerror(errno);
            return false;
        }
        if (pid == 0) {   // the child: it dies with this host (SIGTERM), normal scheduling, its own output
            prctl(PR_SET_PDEATHSIG, SIGTERM);
            if (getppid() != parent) _exit(127);
            sched_param sp{};
            sched_setscheduler(0, SCHED_OTHER, &sp);
            cpu_set_t all;
            CPU_ZERO(&all);
            for (int c = 0; c < CPU_SETSIZE; ++c) CPU_SET(c, &all);
            sched_setaffinity(0, sizeof all, &all);
            if (!log.empty()) {
                const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
                if (fd >= 0) {
                    dup2(fd, 1);
                    dup2(fd, 2);
                }
            }
            execv(av[0], av.data());
            static const char msg[] = "dp_hil: cannot execute the controller\n";   // async-signal-safe only here
            (void)!::write(2, msg, sizeof msg - 1);
            _exit(127);
        }
        return true;
    }
    // true while it runs (or when this host does not own one)
    bool running() {
        if (pid <= 0) return true;
        if (waitpid(pid, &status, WNOHANG) == pid) {
            pid = -1;
            return false;
        }
        return true;
    }
    // the sigstop fault: the process itself stopped, continued when the wall clock reaches cont_at_ns
    bool stopped = false;
    int64_t stopped_at_ns = 0, cont_at_ns = 0;
    pid_t stoppable() const { return pid > 0 ? pid : other; }
    bool suspend(double ms) {
        if (stoppable() <= 0 || kill(stoppable(), SIGSTOP) != 0) return false;
        stopped = true;
        stopped_at_ns = dp::mono_ns();
        cont_at_ns = stopped_at_ns + int64_t(ms * 1e6);
        return true;
    }
    // SIGCONT once the stop is due to end (or at once with force); the time it was stopped [ns], or -1
    // the process stopped until it is seen stopped (/proc: state T, at most 0.1 s), for a moment in which what
    // is sent to it queues in its socket; false if it cannot be stopped
    bool pause() {
        if (stopped || stoppable() <= 0 || kill(stoppable(), SIGSTOP) != 0) return false;
        const std::string stat = "/proc/" + std::to_string(stoppable()) + "/stat";
        for (int i = 0; i < 1000; ++i) {
            std::ifstream f(stat);
            std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
            const auto r = s.rfind(')');
            if (r == std::string::npos || r + 2 >= s.size() || s[r + 2] == 'T' || s[r + 2] == 't') return true;
            usleep(100);
        }
        return true;
    }
    void unpause() { kill(stoppable(), SIGCONT); }
    int64_t resume_if_due(bool force = false) {
        if (!stopped || (!force && dp::mono_ns() < cont_at_ns)) return -1;
        kill(stoppable(), SIGCONT);
        stopped = false;
        return dp::mono_ns() - stopped_at_ns;
    }
    void stop(int sig, double wait_s) {
        resume_if_due(true);
        if (pid <= 0) return;
        kill(pid, sig);
        const int64_t t_end = dp::mono_ns() + int64_t(wait_s * 1e9);
        while (waitpid(pid, &status, WNOHANG) != pid) {
            if (dp::mono_ns() > t_end) {
                kill(pid, SIGKILL);
                waitpid(pid, &status, 0);
                break;
            }
            usleep(2000);
        }
        pid = -1;
    }
    int exit_code() const { return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status); }
};


int fault_index(dp::Fault f) {
    const auto &v = dp::all_faults();
    for (size_t i = 0; i < v.size(); ++i)
        if (v[i] == f) return int(i) + 1;
    return 0;
}

dp::Json dist_json(const dp::Dist &d) {
    dp::Json j;
    j.i("n", d.n).fix("p50", d.p50, 1).fix("p99", d.p99, 1).fix("p999", d.p999, 1).fix("max", d.max, 1)
        .fix("mean", d.mean, 2);
    return j;
}

// One run of the plant host: setup (the fault plan, another node's frames, the plant, the log, the link, the
// controller process, the clock), then cycle k after cycle k (faults, the state out, the answer in, ground
// truth, the plant's step), then finish and report (transport.json: every figure counted in this run).
class Run {
public:
    explicit Run(Args &args) : a(args) {}
    int setup();      // 0, or the exit status: 2 refused input, 1 a part that could not start
    bool cycle();     // cycle k; false: the run ends here (its error, or a signal)
    void finish();    // the last diagnostics, the controller stopped, the floor after the run
    int report();     // transport.json; the exit status
    int64_t k = 0;

private:
    struct Injected {
        int64_t k;
        uint32_t id;
        int dlc;
        uint8_t d[8];
    };
    bool plan_faults(std::string &err);
    bool read_injects(std::string &err);
    bool open_parts(std::string &err);
    void drop_links();
    void event(int32_t kind, int32_t fault, int64_t value_ns, int64_t held);
    void miss();
    void apply_fault(const dp::FaultAt &f, dp_meas_t &m, dp_truth_t &g);
    bool fail(const std::string &why);
    bool controller_faults(const dp::FaultAt &f);
    bool exchange(const dp::FaultAt &f, const dp::WireState &s);
    bool lockstep_wait(const dp::WireState &s, int64_t t_sent);
    void realtime_wait(const dp::WireState &s, int64_t t_sent);
    bool integrate(const dp_truth_t &g);
    void trace_line(int64_t t_cycle);
    void report_floor(dp::Json &j);

    Args &a;
    dp::FaultPlan plan;
    std::vector<Injected> injected;
    dp_plant_params_t pp{};
    vdc_ctrl_params_t cp{};
    dp_plant_t *plant = nullptr;
    int n = 0;
    dp::LogRing log;
    int64_t saturated = 0, not_available = 0;
    std::unique_ptr<dp::Transport> link;
    Controller ctrl;
    bool slcan_links = false;
    dp::RtGrant grant;
    dp::Floor floor_before, floor_after;
    int64_t floor_ns = 0, early_ns = 0, dt_ns = 0, resend_ns = 0;
    std::string ch_truth, ch_sp, ch_ev;
    std::vector<double> latency_us, wake_us, host_us, step_us, send_us;
    // the per-cycle samples, all sized up front: a vector that doubles mid-run stalls the cycle; they never grow
    // inside the loop (counted: sample_buffers_regrown)
    std::vector<double> *const samples[5] = {&latency_us, &wake_us, &host_us, &step_us, &send_us};
    const double *sample_data[5] = {};
    int64_t t_answer = -1;   // when the last answer came in: host_us = from there to the next state sent
    std::vector<int64_t> miss_cycles;
    int64_t misses = 0, resends = 0, resends_deferred = 0, restarts = 0, offset = 0;
    double tau[DP_NARMS][DP_MAX_DOF] = {};
    int64_t held_cycle = -1;
    dp_meas_t frozen{};
    int64_t frozen_until = -1;
    double bias = 0.0, drift = 0.0;   // [N], [N per cycle]
    int64_t stall_until = -1;          // stall: no state leaves before this cycle
    int64_t restart_at_ns = -1;        // restart in real time: the controller process starts again at this time
    bool relink = false;               // ... started, its links not attached yet
    int64_t hold_until = -1;           // hold: the answers before this cycle are not applied
    bool stall_burst = false;
    std::vector<dp::WireState> held_back;   // stall_burst: the states held back, sent at once afterwards
    bool ok = true;
    std::string error;
    int64_t t0 = 0, wall_start = 0, wall_ns = 0, cycles_run = 0;
    // DP_HIL_TRACE=FILE: one line per cycle (k, wake lateness, send, latency [us], misses so far, the cycle's work
    // [us], voluntary and involuntary context switches so far, the CLOCK_MONOTONIC time the state went out [ns], 1
    // if the cycle's state was lost or faulted on purpose), for diagnosis against a kernel trace on the same clock
    std::FILE *trace = nullptr;
    int64_t t_sent_trace = 0;
    int injected_trace = 0;
};

// ---- the fault plan: every kind implemented on this transport, or refused here with the reason
bool Run::plan_faults(std::string &err) {
    for (const auto &s : a.faults)
        if (!plan.add(s, err)) return false;
    for (const auto &kv : plan.scheduled()) {
        const std::string why = dp::kind_refused(kv.second.kind, a.transport, !a.controller.empty(),
                                                 a.stop_pid > 0);
        if (!why.empty()) {
            err = std::string("--fault ") + dp::fault_name(kv.second.kind) + "@" + std::to_string(kv.first) +
                  " refused on " + a.transport + ": " + why;
            return false;
        }
    }
    plan.set_random(a.random_faults, a.transport, a.seed + 1);
    plan.set_loss(a.loss, a.seed);
    return true;
}

// ---- another node's frames (--inject): slcan 't' lines, onto bus a at their cycle
bool Run::read_injects(std::string &err) {
    for (const auto &kv : a.injects) {
        if (a.transport != "can") {
            err = "--inject puts CAN frames on bus a: --transport can only";
            return false;
        }
        std::ifstream in(kv.second, std::ios::binary);
        if (!in) {
            err = "--inject " + kv.second + ": cannot read it";
            return false;
        }
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()), line;
        size_t n_lines = 0;
        for (size_t i = 0; i <= text.size(); ++i) {
            const char ch = i < text.size() ? text[i] : '\r';
            if (ch != '\r' && ch != '\n') {
                line.push_back(ch);
                continue;
            }
            if (line.empty()) continue;
            ++n_lines;
            Injected f{kv.first, 0, 0, {}};
            bool good = line.size() >= 5 && line[0] == 't';
            if (good) {
                f.id = uint32_t(std::strtoul(line.substr(1, 3).c_str(), nullptr, 16));
                f.dlc = line[4] - '0';
                good = f.dlc >= 0 && f.dlc <= 8 && line.size() == size_t(5 + 2 * f.dlc);
                for (int j = 0; good && j < f.dlc; ++j)
                    f.d[j] = uint8_t(std::strtoul(line.substr(size_t(5 + 2 * j), 2).c_str(), nullptr, 16));
            }
            if (!good) {
                err = "--inject " + kv.second + ": line " + std::to_string(n_lines) +
                      " is not an slcan frame (tIIILDD...): " + line;
                return false;
            }
            injected.push_back(f);
            line.clear();
        }
    }
    return true;
}

// ---- plant and the controller's parameters (the setpoint channel recomputes its reference)
bool Run::open_parts(std::string &err) {
    if (!read_plant(a.plant, pp, err)) return false;
    if (params_file_read(a.ctrl.c_str(), &cp, sizeof cp, VDC_SCALAR_CODE) != 0) {
        err.clear();   // params_file_read said why
        return false;
    }
    const int32_t st = dp_plant_create(&pp, &plant);
    if (st != DP_OK) {
        err = std::string("the plant refuses its parameters: ") + dp_status_str(st);
        return false;
    }
    n = pp.arm[0].n_dof;
    if (a.transport == "can" && n != 3) {
        err = "the DBC's frame set carries 3 joints per arm, the plant has " + std::to_string(n);
        return false;
    }
    if (a.transport == "can" && a.link.can_channels.empty()) a.link.can_channels = "can0,can1";
    return log.open(a.log, err);
}

void Run::drop_links() {   // a started controller makes its slcan links anew
    if (!slcan_links) return;
    const size_t c = a.link.can_channels.find(',');
    unlink(a.link.can_channels.substr(0, c).c_str());
    unlink(a.link.can_channels.substr(c + 1).c_str());
}

int Run::setup() {
    std::string err;
    if (!plan_faults(err) || !read_injects(err) || !open_parts(err)) {
        if (!err.empty()) std::fprintf(stderr, "dp_hil: %s\n", err.c_str());
        return 2;
    }
    // ---- transport, controller
    link.reset(a.transport == "lcm" ? dp::make_lcm_transport(log, a.link)
                                    : dp::make_can_transport(log, a.link, &saturated, &not_available));
    ctrl.argv = a.controller;
    ctrl.other = pid_t(a.stop_pid > 0 ? a.stop_pid : -1);
    ctrl.log = a.controller_log;
    slcan_links = a.transport == "can" && a.link.can_interface == "slcan" && !a.controller.empty();
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    // real-time set-up first, so that threads made afterwards (LCM's) inherit it
    grant = dp::rt_setup(a.realtime, a.rt_priority, a.cpu);
    // The machine's floor, half before the run and half after it (the noise of a shared VM drifts)
    floor_ns = int64_t(std::llround(a.dt * 1e9));
    early_ns = int64_t(a.wake_early_us * 1e3);
    if (a.floor_cycles > 0) floor_before = dp::measure_floor(a.floor_cycles - a.floor_cycles / 2, floor_ns, early_ns);
    drop_links();
    if (!ctrl.start(err) || !link->open(err)) {
        std::fprintf(stderr, "dp_hil: %s\n", err.c_str());
        ctrl.stop(SIGTERM, 2.0);
        log.close();
        return 1;
    }
    if (!a.controller.empty() && a.transport == "lcm") usleep(useconds_t(a.start_wait_s * 1e6));
    const std::string &P = a.link.prefix;
    ch_truth = P + "TRUTH";
    ch_sp = P + "SETPOINT";
    ch_ev = P + "HIL";
    dt_ns = int64_t(std::llround(a.dt * 1e9));
    resend_ns = int64_t(a.resend_ms * 1e6);
    for (size_t i = 0; i < std::size(samples); ++i) {
        samples[i]->reserve(size_t(a.cycles));
        sample_data[i] = samples[i]->data();
    }
    wall_start = dp::mono_ns();
    {
        dualarm::run_info_t info;   // the log's first event, as the first cycle starts: who wrote it, which version
        info.utime = dp::now_us();  // the log's clock (CLOCK_MONOTONIC), as every event after it
        info.version = vdc_version();
        info.writer = "dp_hil";
        log.write_msg(info.utime, P + "RUN", info);
    }
    trace = std::getenv("DP_HIL_TRACE") ? std::fopen(std::getenv("DP_HIL_TRACE"), "w") : nullptr;
    return 0;
}

void Run::event(int32_t kind, int32_t fault, int64_t value_ns, int64_t held) {
    dualarm::hil_event_t e{};
    e.utime = dp::now_us();
    e.cycle = k;
    e.kind = kind;
    e.fault = fault;
    e.value_ns = value_ns;
    e.held_cycle = held;
    log.write_msg(e.utime, ch_ev, e);
}

void Run::miss() {
    ++misses;
    if (miss_cycles.size() < 1000) miss_cycles.push_back(k);
}

bool Run::fail(const std::string &why) {
    ok = false;
    error = why;
    return false;
}

// step 1: the sensor faults and the plan's state changes of this cycle's fault
void Run::apply_fault(const dp::FaultAt &f, dp_meas_t &m, dp_truth_t &g) {
    switch (f.kind) {
    case dp::Fault::Nan:      // a valid message with NaN in a field (CAN: sent as not available)
        m.q[0][1] = NAN;
        break;
    case dp::Fault::Spike:    // one reading of arm a's wrist f_x off by ARG newtons
        m.wrench[0][0] += f.has_arg ? f.arg : 300.0;
        break;
    case dp::Fault::Freeze:   // every sensor stuck at this cycle's values for ARG cycles
        frozen = m;
        frozen_until = k + int64_t(f.has_arg ? f.arg : 200.0);
        break;
    case dp::Fault::Bias:     // the contact-force sensor reads ARG newtons too much from now on
        bias += f.arg;
        break;
    case dp::Fault::Drift:    // ... a bias that grows by ARG newtons per second from now on
        drift += (f.has_arg ? f.arg : 10.0) * a.dt;
        break;
    case dp::Fault::Stall:          // ARG cycles on the held command, no state sent
    case dp::Fault::StallBurst:     // ... and then the held-back states all at once
        stall_until = k + int64_t(f.has_arg ? f.arg : 20.0);
        stall_burst = f.kind == dp::Fault::StallBurst;
        held_back.clear();
        break;
    case dp::Fault::Hold:           // the answers of ARG cycles come too late for the drive
        hold_until = k + int64_t(f.has_arg ? f.arg : 20.0);
        break;
    case dp::Fault::PlantRestart:   // the plant starts over: initial state, cycle counter 0
        dp_plant_reset(plant);
        dp_plant_measure(plant, &m);
        dp_plant_truth(plant, &g);
        offset = k;
        break;
    default:
        break;
    }
    if (k < frozen_until) {
        const double t = m.t;
        m = frozen;
        m.t = t;
    }
    bias += drift;
    m.f_contact += bias;
}

// the faults on the controller process: sigstop, restart (killed, and started again)
bool Run::controller_faults(const dp::FaultAt &f) {
    std::string err;
    if (f.kind == dp::Fault::Sigstop && !ctrl.suspend(f.has_arg ? f.arg : 200.0))
        return fail(std::string("sigstop: cannot stop the controller process: ") + std::strerror(errno));
    if (f.kind == dp::Fault::Restart && a.realtime) {
        // the controller dies and comes back ARG ms of wall time later; the plant runs on meanwhile, in real
        // time, on the command it holds, and the new process takes over whenever its links are up
        ctrl.stop(SIGKILL, 1.0);
        if (a.transport == "can") link->close();   // its links went with it (LCM's bus stays)
        drop_links();
        restart_at_ns = dp::mono_ns() + int64_t((f.has_arg ? f.arg : 300.0) * 1e6);
        relink = false;
    } else if (f.kind == dp::Fault::Restart) {   // lockstep: the controller dies and comes back, the plant waits
        ctrl.stop(SIGKILL, 1.0);
        if (a.transport == "can") link->close();   // its links went with it (LCM's bus stays)
        drop_links();
        usleep(useconds_t((f.has_arg ? f.arg : 300.0) * 1e3));
        if (!ctrl.start(err) || !link->open(err)) return fail(err);
        if (a.transport == "lcm") usleep(useconds_t(a.start_wait_s * 1e6));
        ++restarts;
        event(5, 0, 0, -1);
    }
    if (restart_at_ns >= 0 || relink) {   // real time: no controller process yet, or its links not up
        if (restart_at_ns >= 0 && dp::mono_ns() >= restart_at_ns) {
            if (!ctrl.start(err)) return fail(err);
            restart_at_ns = -1;
            relink = true;
        }
        if (relink && link->try_open(err)) {
            relink = false;
            ++restarts;
            event(5, 0, 0, -1);
        }
    }
    return true;
}

bool Run::cycle() {
    // the clock: cycle 0 is a handshake (lockstep), the real-time clock starts when its answer is in
    if (a.realtime && k > 0) {
        const int64_t T = t0 + (k - 1) * dt_ns;
        dp::wait_until_ns(T, int64_t(a.wake_early_us * 1e3));
        wake_us.push_back(double(dp::mono_ns() - T) * 1e-3);
    }
    const int64_t t_cycle = trace ? dp::mono_ns() : 0;
    link->set_cycle(k);
    if (const int64_t stopped_ns = ctrl.resume_if_due(); stopped_ns >= 0)
        event(6, fault_index(dp::Fault::Sigstop), stopped_ns, held_cycle);
    const dp::FaultAt f = plan.at(k);
    if (f.kind != dp::Fault::None) event(3, fault_index(f.kind), 0, -1);
    injected_trace = f.kind != dp::Fault::None;
    dp_meas_t m;
    dp_plant_measure(plant, &m);
    dp_truth_t g;
    dp_plant_truth(plant, &g);
    apply_fault(f, m, g);
    dp::WireState s;
    s.k = k;
    s.w = k - offset;
    s.utime = std::llround(double(s.w) * a.dt * 1e6);
    s.n_dof = n;
    s.m = m;
    s.applied = a.applied_cycle ? held_cycle : -1;   // the command tau held over the last period
    s.tau_known = a.applied_cycle;
    if (s.tau_known) copy_n(&s.tau[0][0], &tau[0][0], DP_NARMS * DP_MAX_DOF);
    if (f.kind == dp::Fault::Pause || f.kind == dp::Fault::Delay) {   // the plant stops / the state leaves late
        const double ms = f.has_arg ? f.arg : (f.kind == dp::Fault::Pause ? 300.0 : 20.0);
        link->pump(dp::mono_ns() + int64_t(ms * 1e6));
    }
    if (!controller_faults(f) || !exchange(f, s)) return false;
    if (!integrate(g)) return false;
    if (trace) trace_line(t_cycle);
    if (a.progress && k % 500 == 0) {
        std::fprintf(stderr, "\r%s: cycle %lld/%lld", a.transport.c_str(), static_cast<long long>(k),
                     static_cast<long long>(a.cycles));
    }
    return true;
}

// steps 2-3: the state out and its answer in, or a cycle on the held command (no controller, a stall)
bool Run::exchange(const dp::FaultAt &f, const dp::WireState &s) {
    if (restart_at_ns >= 0 || relink) {
        // nobody to send to: the plant runs this cycle on the held command
        miss();
        event(1, fault_index(dp::Fault::Restart), -1, held_cycle);
        link->pump(t0 + k * dt_ns);
        return true;
    }
    if (k < stall_until) {
        // the link is stalled: the plant runs this cycle on the held command, nothing goes out
        if (stall_burst) held_back.push_back(s);
        if (a.realtime) {
            miss();
            event(1, fault_index(dp::Fault::Stall), -1, held_cycle);
            link->pump(t0 + k * dt_ns);
        } else {
            link->pump(dp::mono_ns());
        }
        return true;
    }
    if (!held_back.empty()) {   // the end of a stall_burst: the held-back states, oldest first, at once
        // over LCM a controller process this host can stop is stopped while they go out, so that all of them
        // are queued in its socket when it next reads, as after a real stall (a controller that runs on the
        // other core would otherwise take each datagram as it lands, one by one, as a live link's); the
        // pseudo-terminal of CAN is not stopped for: its buffer could fill and block this host
        const bool paused = a.transport == "lcm" && ctrl.pause();
        for (const auto &h : held_back) link->send_state(h, dp::Fault::None, false);
        if (paused) ctrl.unpause();
        held_back.clear();
    }
    for (const auto &x : injected)
        if (x.k == k) link->send_raw(0, x.id, x.d, x.dlc);
    const bool lost = plan.lost();
    injected_trace |= lost;
    const int64_t t_sent = dp::mono_ns();
    t_sent_trace = t_sent;
    if (t_answer > 0 && f.kind == dp::Fault::None && !a.realtime) host_us.push_back(double(t_sent - t_answer) * 1e-3);
    link->send_state(s, f.kind, lost);
    send_us.push_back(double(dp::mono_ns() - t_sent) * 1e-3);
    if (!a.realtime || k == 0) return lockstep_wait(s, t_sent);
    realtime_wait(s, t_sent);
    return true;
}

// lockstep: wait for the answer of w, re-sending the state after resend_ms of silence
bool Run::lockstep_wait(const dp::WireState &s, int64_t t_sent) {
    int64_t waited = 0;
    auto next_deadline = [&](int64_t from) {   // a stopped controller is continued on time meanwhile
        return ctrl.stopped ? std::min(from + resend_ns, std::max(from, ctrl.cont_at_ns)) : from + resend_ns;
    };
    for (int64_t deadline = next_deadline(t_sent); !link->wait(s.w, deadline, true);
         deadline = next_deadline(dp::mono_ns())) {
        if (g_stop) break;
        if (const int64_t stopped_ns = ctrl.resume_if_due(); stopped_ns >= 0) {
            event(6, fault_index(dp::Fault::Sigstop), stopped_ns, held_cycle);
            continue;
        }
        if (!ctrl.running() && !a.keep_waiting)
            return fail("the controller process exited (" + std::to_string(ctrl.exit_code()) + ") at cycle " +
                        std::to_string(k));
        waited += resend_ns;
        if (double(waited) * 1e-9 > a.give_up_s)
            return fail("no command for cycle " + std::to_string(k) + " after " + std::to_string(a.give_up_s) + " s");
        // the controller answered something (older copies) within the last interval: it is working
        // through a queue, and another copy would only lengthen it; the re-send waits for silence
        if (link->last_rx_ns > dp::mono_ns() - resend_ns) {
            ++resends_deferred;
            continue;
        }
        link->resend();   // lost on the way, or the controller is away: again
        ++resends;
        event(4, 0, 0, -1);
    }
    if (g_stop) return false;
    latency_us.push_back(double(link->answer.rx_ns - t_sent) * 1e-3);
    if (k < hold_until) {   // too late for the drive: it holds what it has
        event(1, fault_index(dp::Fault::Hold), 0, held_cycle);
    } else {
        copy_n(&tau[0][0], &link->answer.tau[0][0], DP_NARMS * DP_MAX_DOF);
        held_cycle = link->answer.cycle;
    }
    t_answer = dp::mono_ns();
    if (k == 0) t0 = dp::mono_ns() + dt_ns;
    return true;
}

// real time: the answer until T_{k+1}, or a deadline miss that holds the newest command there is
void Run::realtime_wait(const dp::WireState &s, int64_t t_sent) {
    const int64_t T_next = t0 + k * dt_ns;
    if (link->wait(s.w, T_next, false) && k >= hold_until) {
        latency_us.push_back(double(link->answer.rx_ns - t_sent) * 1e-3);
        copy_n(&tau[0][0], &link->answer.tau[0][0], DP_NARMS * DP_MAX_DOF);
        held_cycle = link->answer.cycle;
    } else if (k < hold_until) {   // too late for the drive: it holds what it has
        miss();
        event(1, fault_index(dp::Fault::Hold), 0, held_cycle);
    } else {
        // a deadline miss: hold the newest command there is, as a drive would
        miss();
        const dp::Command &nw = link->newest;
        if (nw.cycle >= 0 && nw.cycle != held_cycle) {
            copy_n(&tau[0][0], &nw.tau[0][0], DP_NARMS * DP_MAX_DOF);
            held_cycle = nw.cycle;
        }
        event(1, 0, nw.cycle >= 0 ? dp::mono_ns() - nw.rx_ns : -1, held_cycle);
    }
}

// step 4: ground truth and setpoint of cycle k; tau is held over [t_k, t_k + dt)
bool Run::integrate(const dp_truth_t &g) {
    const int64_t utime_k = std::llround(double(k) * a.dt * 1e6);
    const dualarm::ground_truth_t gt = dp::truth_msg(k, utime_k, g, tau, n);
    log.write_msg(dp::now_us(), ch_truth, gt);
    vdc_setpoint_t sp;
    vdc_ctrl_internal_setpoint(&cp, vdc_real(double(k) * a.dt), &sp);
    const dualarm::setpoint_t sm = dp::setpoint_msg(k, utime_k, sp);
    log.write_msg(dp::now_us(), ch_sp, sm);
    for (int arm = 0; arm < 2; ++arm)
        for (int i = n; i < DP_MAX_DOF; ++i) tau[arm][i] = 0.0;
    const int64_t t_step = dp::mono_ns();
    const int32_t st = dp_plant_step(plant, tau, a.dt);
    step_us.push_back(double(dp::mono_ns() - t_step) * 1e-3);
    if (st != DP_OK) {
        fail("the plant failed at cycle " + std::to_string(k) + ": " + dp_status_str(st));
        ++k;   // this cycle ran
        return false;
    }
    return true;
}

void Run::trace_line(int64_t t_cycle) {
    // and the cycle's own work from its wake-up [us], the thread's context switches so far (voluntary,
    // involuntary: another thread took the CPU)
    rusage ru{};
    getrusage(RUSAGE_THREAD, &ru);
    std::fprintf(trace, "%lld %.1f %.1f %.1f %d %.1f %ld %ld %lld %d\n", static_cast<long long>(k),
                 wake_us.empty() ? 0.0 : wake_us.back(), send_us.back(),
                 latency_us.empty() ? 0.0 : latency_us.back(), int(misses),
                 double(dp::mono_ns() - t_cycle) * 1e-3, ru.ru_nvcsw, ru.ru_nivcsw,
                 static_cast<long long>(t_sent_trace), injected_trace);
}

void Run::finish() {
    wall_ns = dp::mono_ns() - wall_start;
    if (trace) std::fclose(trace);
    cycles_run = k;
    if (a.progress) std::fprintf(stderr, "\n");
    if (g_stop && error.empty()) error = "stopped by a signal at cycle " + std::to_string(k);
    // the last diagnostics; shorter than the controller's timeout
    link->pump(dp::mono_ns() + 50000000LL);
    ctrl.stop(SIGTERM, 5.0);
    link->close();
    log.close();
    dp_plant_destroy(plant);
    if (a.floor_cycles > 1) floor_after = dp::measure_floor(a.floor_cycles / 2, floor_ns, early_ns);
}

void Run::report_floor(dp::Json &j) {
    if (a.floor_cycles <= 0) return;
    dp::Floor floor;
    floor.cycles = floor_before.cycles + floor_after.cycles;
    floor.misses = floor_before.misses + floor_after.misses;
    std::vector<double> v = floor_before.samples;
    v.insert(v.end(), floor_after.samples.begin(), floor_after.samples.end());
    floor.lateness_us = dp::dist_of(v);
    dp::Json fl;
    fl.i("cycles", floor.cycles).i("misses", floor.misses).obj("lateness_us", dist_json(floor.lateness_us));
    fl.i("misses_before_run", floor_before.misses).i("misses_after_run", floor_after.misses);
    fl.fix("p999_us_before_run", floor_before.lateness_us.p999, 1).fix("p999_us_after_run", floor_after.lateness_us.p999, 1);
    fl.i("involuntary_switches", floor_before.involuntary_switches + floor_after.involuntary_switches);
    j.obj("floor", fl);
    if (a.floor_load) {   // the same loop with every other CPU kept busy, after the run
        const dp::Floor fb = dp::measure_floor(a.floor_cycles, floor_ns, early_ns, true);
        dp::Json lo;
        lo.i("cycles", fb.cycles).i("misses", fb.misses).obj("lateness_us", dist_json(fb.lateness_us))
            .i("involuntary_switches", fb.involuntary_switches);
        j.obj("floor_loaded", lo);
    }
    j.i("floor_deadline_misses", floor.misses).fix("floor_latency_us_p999", floor.lateness_us.p999, 1);
}

// ---- transport.json: every figure counted in this run
int Run::report() {
    const dp::Dist lat = dp::dist_of(latency_us), wake = dp::dist_of(wake_us);
    dp::Json j;
    j.s("transport", a.transport).s("mode", a.realtime ? "realtime" : "lockstep").s("host", "dp_hil (C++)");
    j.i("cycles", cycles_run).i("cycles_asked", a.cycles).b("completed", ok && error.empty() && cycles_run == a.cycles);
    if (!error.empty()) j.s("error", error);
    j.fix("wall_s", double(wall_ns) * 1e-9, 3);
    j.fix("round_trips_per_s", double(cycles_run) / (double(wall_ns) * 1e-9), 1);
    j.fix("latency_us_p50", lat.p50, 1).fix("latency_us_p99", lat.p99, 1).fix("latency_us_p999", lat.p999, 1)
        .fix("latency_us_max", lat.max, 1).i("latency_samples", lat.n);
    j.i("deadline_misses", misses);
    int regrown = 0;
    for (size_t i = 0; i < std::size(samples); ++i) regrown += samples[i]->data() != sample_data[i];
    j.i("sample_buffers_regrown", regrown);
    std::string mc = "[";
    for (size_t i = 0; i < miss_cycles.size() && i < 50; ++i) mc += (i ? ", " : "") + std::to_string(miss_cycles[i]);
    j.raw("deadline_miss_cycles_first", mc + "]");
    j.i("late_commands", link->late_commands);
    j.obj("wake_lateness_us", dist_json(wake));
    j.obj("plant_step_us", dist_json(dp::dist_of(step_us)));
    j.obj("send_us", dist_json(dp::dist_of(send_us)));
    if (!a.realtime) j.obj("host_turnaround_us", dist_json(dp::dist_of(host_us)));
    j.i("state_resends", resends).i("state_resends_deferred", resends_deferred).i("controller_restarts_by_host", restarts);
    j.i("states_lost_on_purpose", plan.lost_count);
    dp::Json inj, rnd;
    for (const auto &kv : plan.injected) inj.i(kv.first, kv.second);
    for (const auto &kv : plan.injected_random) rnd.i(kv.first, kv.second);
    j.obj("faults_injected", inj).obj("random_faults_injected", rnd);
    j.i("messages_sent", link->tx_messages).i("messages_received", link->rx_messages)
        .i("received_undecodable", link->rx_undecodable);
    if (a.transport == "can") j.i("saturated_on_encode", saturated).i("sent_as_not_available", not_available);
    link->report(j);
    dp::Json r;
    r.fix("spin_us", a.spin_us, 0).fix("wake_early_us", a.wake_early_us, 0);
    r.b("asked", grant.asked).b("sched_fifo", grant.sched_fifo).i("priority", grant.priority)
        .b("mlockall", grant.mlockall).i("cpu", grant.cpu).s("refused", grant.notes);
    j.obj("scheduling", r);
    j.b("sched_fifo", grant.sched_fifo).b("mlockall", grant.mlockall);
    report_floor(j);
    j.i("log_events", int64_t(log.events())).i("log_bytes", int64_t(log.bytes()))
        .i("log_producer_waits", int64_t(log.producer_waits())).i("log_write_errors", int64_t(log.write_errors()));
    {
        std::ofstream out(a.report);
        out << j.str() << "\n";
    }
    if (!error.empty()) {
        std::fprintf(stderr, "dp_hil: %s\n", error.c_str());
        return 1;
    }
    return 0;
}

}  // namespace

int main(int argc, char **argv) {
    Args a;
    std::string err;
    if (!parse(argc, argv, a, err)) {
        std::fprintf(stderr, "dp_hil: %s\n", err.c_str());
        usage();
        return 2;
    }
    static Run run(a);   // static: the controller's parameters and the plant's are large
    if (const int rc = run.setup(); rc != 0) return rc;
    for (run.k = 0; run.k < a.cycles && !g_stop; ++run.k)
        if (!run.cycle()) break;
    run.finish();
    return run.report();
}
