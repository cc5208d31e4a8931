#include "rt.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <atomic>
#include <thread>

namespace dp {

int64_t mono_ns() {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void sleep_until_ns(int64_t t_ns) {
    timespec ts;
    ts.tv_sec = time_t(t_ns / 1000000000LL);
    ts.tv_nsec = long(t_ns % 1000000000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
}

void wait_until_ns(int64_t t_ns, int64_t early_ns) {
    if (early_ns > 0) sleep_until_ns(t_ns - early_ns);
    else sleep_until_ns(t_ns);
    while (mono_ns() < t_ns) {
    }
}

RtGrant rt_setup(bool realtime, int priority, int cpu) {
    RtGrant g;
    if (!realtime) return g;
    g.asked = true;
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
        g.mlockall = true;
    } else {
        g.notes += std::string("mlockall: ") + std::strerror(errno) + "; ";
    }
    if (cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(cpu, &set);
        if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0) {
            g.cpu = cpu;
        } else {
            g.notes += "affinity to CPU " + std::to_string(cpu) + " refused; ";
        }
    }
    if (priority > 0) {
        sched_param sp{};
        sp.sched_priority = priority;
        const int r = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
        if (r == 0) {
            g.sched_fifo = true;
            g.priority = priority;
        } else {
            g.notes += std::string("SCHED_FIFO: ") + std::strerror(r) + "; ";
        }
    }
    return g;
}

Dist dist_of(std::vector<double> v) {
    Dist d;
    d.n = int64_t(v.size());
    if (v.empty()) return d;
    std::sort(v.begin(), v.end());
    auto q = [&](double p) {   // linear interpolation between order statistics (numpy's default)
        const double x = p * double(v.size() - 1);
        const size_t i = size_t(std::floor(x));
        const size_t j = std::min(i + 1, v.size() - 1);
        return v[i] + (v[j] - v[i]) * (x - double(i));
    };
    d.p50 = q(0.50);
    d.p99 = q(0.99);
    d.p999 = q(0.999);
    d.max = v.back();
    double s = 0;
    for (double x : v) s += x;
    d.mean = s / double(v.size());
    return d;
}

Floor measure_floor(int64_t cycles, int64_t dt_ns, int64_t early_ns, bool load_others) {
    Floor f;
    std::vector<double> late;
    late.reserve(size_t(cycles));
    std::atomic<bool> busy{load_others};
    std::vector<std::thread> load;
    if (load_others) {
        const int here = sched_getcpu(), n = int(std::thread::hardware_concurrency());
        for (int c = 0; c < n && c < CPU_SETSIZE; ++c) {
            if (c == here) continue;
            load.emplace_back([&busy, c] {
                cpu_set_t one;
                CPU_ZERO(&one);
                CPU_SET(c, &one);
                pthread_setaffinity_np(pthread_self(), sizeof one, &one);
                sched_param sp{};
                pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
                volatile uint64_t x = 0;
                while (busy.load(std::memory_order_relaxed)) x = x + 1;
            });
        }
    }
    rusage r0{}, r1{};
    getrusage(RUSAGE_THREAD, &r0);
    int64_t t = mono_ns() + dt_ns;
    for (int64_t k = 0; k < cycles; ++k, t += dt_ns) {
        wait_until_ns(t, early_ns);
        const int64_t l = mono_ns() - t;
        late.push_back(double(l) * 1e-3);
        if (l > dt_ns) ++f.misses;
    }
    getrusage(RUSAGE_THREAD, &r1);
    busy = false;
    for (auto &th : load) th.join();
    f.involuntary_switches = r1.ru_nivcsw - r0.ru_nivcsw;
    f.cycles = cycles;
    f.lateness_us = dist_of(late);
    f.samples = std::move(late);
    return f;
}

}  // namespace dp
