// Real-time set-up and the clock of the plant host.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace dp {

int64_t mono_ns();                       // CLOCK_MONOTONIC [ns]
void sleep_until_ns(int64_t t_ns);       // clock_nanosleep(TIMER_ABSTIME), retried on EINTR
// Sleep until early_ns before t_ns, then spin to t_ns: the wake-up lateness of a sleeping thread
// (tens of microseconds on a VM) no longer lands on the deadline. early_ns = 0: sleep only.
void wait_until_ns(int64_t t_ns, int64_t early_ns);

// What the system granted (each tried only when asked for).
struct RtGrant {
    bool asked = false;
    bool sched_fifo = false;
    int priority = 0;
    bool mlockall = false;
    int cpu = -1;                        // pinned to this CPU, -1: not pinned
    std::string notes;                   // why something was refused
};
RtGrant rt_setup(bool realtime, int priority, int cpu);

// Percentiles and extremes of a sample [us].
struct Dist {
    int64_t n = 0;
    double p50 = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
};
Dist dist_of(std::vector<double> v);

// The machine's own floor: an empty loop at the period dt_ns with absolute
// deadlines, under the scheduling the host got. Wake-up lateness [us] of each
// cycle; a "miss" is a wake-up later than one period.
// With load_others, a busy thread (normal scheduling) runs on every other CPU meanwhile: the load a
// real-time run puts on the machine besides its cycle thread (the controller, the pseudo-terminals' work).
struct Floor {
    int64_t cycles = 0, misses = 0;
    int64_t involuntary_switches = 0;    // the loop's thread taken off its CPU by another thread
    Dist lateness_us;
    std::vector<double> samples;         // lateness of each cycle [us]
};
Floor measure_floor(int64_t cycles, int64_t dt_ns, int64_t early_ns, bool load_others = false);

}  // namespace dp
