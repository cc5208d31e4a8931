// The LCM transport's own floor on this machine: two processes, one message
// each way per round trip, nothing else (no plant, no controller, no log).
//   lcm_pingpong echo URL            answers every PING with a PONG of the same bytes
//   lcm_pingpong ping URL N BYTES    N round trips; prints "round_trips_per_s p50_us p99_us"
#include <lcm/lcm.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "rt.hpp"

namespace {
lcm_t *g_lc = nullptr;
bool g_got = false;
void on_ping(const lcm_recv_buf_t *rb, const char *, void *) { lcm_publish(g_lc, "PONG", rb->data, rb->data_size); }
void on_pong(const lcm_recv_buf_t *, const char *, void *) { g_got = true; }
}  // namespace

int main(int argc, char **argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: lcm_pingpong echo URL | ping URL N BYTES\n");
        return 2;
    }
    g_lc = lcm_create(argv[2]);
    if (!g_lc) {
        std::fprintf(stderr, "lcm_pingpong: cannot open %s\n", argv[2]);
        return 1;
    }
    if (std::strcmp(argv[1], "echo") == 0) {
        lcm_subscribe(g_lc, "PING", on_ping, nullptr);
        for (;;) lcm_handle(g_lc);
    }
    const long n = argc > 3 ? std::atol(argv[3]) : 10000;
    const size_t bytes = argc > 4 ? size_t(std::atol(argv[4])) : 300;
    std::vector<uint8_t> buf(bytes, 0x5A);
    lcm_subscribe(g_lc, "PONG", on_pong, nullptr);
    // the echo process may not have subscribed yet: the first answer opens the run
    for (g_got = false; !g_got;) {
        lcm_publish(g_lc, "PING", buf.data(), unsigned(buf.size()));
        lcm_handle_timeout(g_lc, 50);
    }
    std::vector<double> rt;
    rt.reserve(size_t(n));
    const int64_t t0 = dp::mono_ns();
    for (long i = 0; i < n; ++i) {
        const int64_t t = dp::mono_ns();
        g_got = false;
        lcm_publish(g_lc, "PING", buf.data(), unsigned(buf.size()));
        while (!g_got) lcm_handle(g_lc);
        rt.push_back(double(dp::mono_ns() - t) * 1e-3);
    }
    const double s = double(dp::mono_ns() - t0) * 1e-9;
    const dp::Dist d = dp::dist_of(rt);
    std::printf("%.1f %.1f %.1f\n", double(n) / s, d.p50, d.p99);
    return 0;
}
