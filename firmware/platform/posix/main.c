/**
 * vdc_ctrl_app: the controller as its own process (host-in-the-loop).
 *
 *   vdc_ctrl_app --params FILE [--transport lcm|can|canfd] [--dt 0.001] [--timeout-ms 100]
 *                [--lcm-url URL] [--lcm-url-out URL] [--lcm-rx liblcm|direct] [--prefix DUALARM_]
 *                [--can-link DIR] [--diag-log FILE] [--idle-exit-s S]
 *                [--rt-priority P] [--cpu N] [--expect-spin-us US]
 *   vdc_ctrl_app --device-key KEYFILE [--param-store FILE] --transport can --can-link DIR ...
 *
 * --device-key KEYFILE: the controller takes its parameter set over CAN as a
 * board does (param_rx.h, docs/targets.md): a signed set under this key, in
 * maintenance, newer than the one it runs; until one runs, the law answers
 * nothing. --param-store FILE keeps the accepted set (replaced whole: a new
 * file, synced, then renamed over the old) and runs it again at the next
 * start, its tag checked again, so that a restarted controller is ready
 * without a host. --params and --device-key exclude each other: the set
 * comes from a file or over the bus.
 *
 * --rt-priority P (1-99) asks for SCHED_FIFO at P and locks the process's
 * memory (mlockall); --cpu N pins it to CPU N. What was granted and what was
 * refused is printed on stderr at the start; a refusal is not an error.
 * --lcm-rx direct reads the state group's packets in this thread (see
 * link_lcm.c); --expect-spin-us US (with it) sleeps until US before the next
 * state is due (one period after the last) and polls without sleeping until
 * US after: on a busy PC a sleeping thread wakes tens of microseconds late.
 *
 * LCM: subscribes <prefix>STATE, publishes <prefix>COMMAND, <prefix>DIAG and
 * <prefix>LINK for every accepted state. CAN: see link_can.c. Stops on
 * SIGINT/SIGTERM or after --idle-exit-s seconds without any valid state.
 */
#ifndef _GNU_SOURCE /* C++ compilers define it (the fixed-point build) */
#define _GNU_SOURCE /* sched_setaffinity */
#endif
#include <errno.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <unistd.h>

#include "app.h"
#include "app_link.h"
#include "persist_file.h"

static volatile sig_atomic_t g_stop = 0;
static void on_signal(int s)
{
    (void)s;
    g_stop = 1;
}

static void usage(void)
{
    fprintf(stderr, "usage: vdc_ctrl_app --params FILE | --device-key KEYFILE [--param-store FILE]\n"
                    "                    [--transport lcm|can|canfd] [--dt S] [--timeout-ms MS] [--timeout-stop hold|ramp|zero] [--persist FILE]\n"
                    "                    [--lcm-url URL] [--lcm-url-out URL] [--lcm-rx liblcm|direct] [--prefix P] [--can-link DIR] [--diag-log FILE] [--idle-exit-s S]\n"
                    "                    [--rt-priority P] [--cpu N] [--expect-spin-us US]\n");
}

/* Real-time scheduling where the system grants it; reports what it got. */
static void rt_setup(int priority, int cpu)
{
    if (cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(cpu, &set);
        fprintf(stderr, "vdc_ctrl_app: CPU %d %s\n", cpu, sched_setaffinity(0, sizeof set, &set) == 0 ? "pinned" : "refused");
    }
    if (priority > 0) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        sp.sched_priority = priority;
        fprintf(stderr, "vdc_ctrl_app: mlockall %s, SCHED_FIFO %d %s\n",
                mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? "granted" : "refused", priority,
                sched_setscheduler(0, SCHED_FIFO, &sp) == 0 ? "granted" : "refused");
    }
}

static void on_persist(void *ctx, const vdc_persist_slot_t *s)
{
    persist_file_offer((persist_file_t *)ctx, s);
}

/* --param-store: the accepted signed set, kept whole */
static const char *g_store_path;

/* prx_store_fn: the set into a new file, synced, renamed over the old one: a crash leaves the one or the other */
static void store_set(void *ctx, const uint8_t *set, uint32_t len, uint32_t version)
{
    char tmp[1024];
    int fd, ok;
    (void)ctx;
    if (g_store_path == NULL) return;
    snprintf(tmp, sizeof tmp, "%s.new", g_store_path);
    fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ok = fd >= 0 && write(fd, set, len) == (ssize_t)len && fsync(fd) == 0;
    if (fd >= 0) close(fd);
    ok = ok && rename(tmp, g_store_path) == 0;
    fprintf(stderr, "vdc_ctrl_app: %s: parameter set version %u %s\n", g_store_path, (unsigned)version,
            ok ? "kept" : "NOT kept");
    if (!ok) unlink(tmp);
}

/* the bytes of a file of at most max bytes: their number, or -1 (errno; EFBIG: longer) */
static long read_small_file(const char *path, uint8_t *buf, size_t max)
{
    FILE *f = fopen(path, "rb");
    size_t n;
    int more;
    if (f == NULL) return -1;
    n = fread(buf, 1, max, f);
    more = fgetc(f) != EOF;
    fclose(f);
    if (more) {
        errno = EFBIG;
        return -1;
    }
    return (long)n;
}

/* the parameter path: the device key read, the kept set run when there is one. 0, or -1 (why on stderr). */
static int params_over_can(link_params_t *pp, app_t *app, app_t *check, vdc_ctrl_params_t *set, double dt,
                           const char *key_path, const char *store_path)
{
    uint8_t key[PRX_KEY_MAX];
    static uint8_t kept[PRX_MAX];
    long n = read_small_file(key_path, key, sizeof key);
    if (n < 0) {
        fprintf(stderr, "vdc_ctrl_app: --device-key %s: %s\n", key_path,
                errno == EFBIG ? "longer than a device key (64 bytes)" : strerror(errno));
        return -1;
    }
    param_app_init(&pp->app, app, check, set, (app_seconds_t)dt);
    param_rx_init(&pp->rx, key, (uint32_t)n, 0u, param_app_safe, param_app_apply, &pp->app);
    memset(key, 0, sizeof key);
    if (pp->rx.key_len == 0u) {
        fprintf(stderr, "vdc_ctrl_app: --device-key %s: a device key is %u to %u bytes, not all 0xFF (%ld bytes)\n",
                key_path, PRX_KEY_MIN, PRX_KEY_MAX, n);
        return -1;
    }
    g_store_path = store_path;
    param_rx_set_store(&pp->rx, store_set);
    if (store_path == NULL) {
        fprintf(stderr, "vdc_ctrl_app: waiting for a parameter set on bus a (no --param-store)\n");
        return 0;
    }
    n = read_small_file(store_path, kept, sizeof kept);
    if (n < 0 && errno == ENOENT) {
        fprintf(stderr, "vdc_ctrl_app: %s: empty; waiting for a parameter set on bus a\n", store_path);
    } else if (n < 0) {
        fprintf(stderr, "vdc_ctrl_app: %s: %s; waiting for a parameter set on bus a\n", store_path,
                errno == EFBIG ? "longer than a signed set" : strerror(errno));
    } else {
        prx_reply_t r;
        if (param_rx_boot(&pp->rx, kept, (uint32_t)n, &r) == 0) {
            fprintf(stderr, "vdc_ctrl_app: %s: parameter set version %u runs\n", store_path, (unsigned)pp->rx.version);
        } else {
            fprintf(stderr, "vdc_ctrl_app: %s: refused (code %u: %s); waiting for a parameter set on bus a\n",
                    store_path, (unsigned)r.code, r.msg != NULL ? r.msg : "?");
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    int rt_priority = 0, cpu = -1;
    static app_t app;
    link_opts_t o;
    const char *params = NULL, *transport = "lcm", *timeout_stop = "hold", *persist_path = NULL;
    const char *key_path = NULL, *store_path = NULL;
    static link_params_t pp;
    static app_t check;
    static vdc_ctrl_params_t set;
    static persist_file_t store;
    double dt = 0.001;
    int i, rc;
    memset(&o, 0, sizeof o);
    o.lcm_url = "udpm://239.255.76.67:7667?ttl=0";
    o.prefix = "DUALARM_";
    o.timeout_ms = 100;
    o.idle_exit_s = 0.0;
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        if (v == NULL) {
            usage();
            return 2;
        }
        if (strcmp(a, "--params") == 0) params = v;
        else if (strcmp(a, "--transport") == 0) transport = v;
        else if (strcmp(a, "--dt") == 0) dt = atof(v);
        else if (strcmp(a, "--timeout-ms") == 0) o.timeout_ms = atoi(v);
        else if (strcmp(a, "--timeout-stop") == 0) timeout_stop = v;
        else if (strcmp(a, "--persist") == 0) persist_path = v;
        else if (strcmp(a, "--device-key") == 0) key_path = v;
        else if (strcmp(a, "--param-store") == 0) store_path = v;
        else if (strcmp(a, "--lcm-url") == 0) o.lcm_url = v;
        else if (strcmp(a, "--lcm-url-out") == 0) o.lcm_url_out = v;
        else if (strcmp(a, "--lcm-rx") == 0) o.lcm_rx = v;
        else if (strcmp(a, "--expect-spin-us") == 0) o.expect_spin_us = atoi(v);
        else if (strcmp(a, "--prefix") == 0) o.prefix = v;
        else if (strcmp(a, "--can-link") == 0) o.can_dir = v;
        else if (strcmp(a, "--idle-exit-s") == 0) o.idle_exit_s = atof(v);
        else if (strcmp(a, "--diag-log") == 0) o.diag_log = v;
        else if (strcmp(a, "--rt-priority") == 0) rt_priority = atoi(v);
        else if (strcmp(a, "--cpu") == 0) cpu = atoi(v);
        else {
            usage();
            return 2;
        }
        ++i;
    }
    if ((params == NULL) == (key_path == NULL) || o.timeout_ms <= 0) {
        if (params != NULL && key_path != NULL) {
            fprintf(stderr, "vdc_ctrl_app: --params and --device-key: the set comes from a file or over the bus\n");
        }
        usage();
        return 2;
    }
    if (key_path != NULL && strcmp(transport, "can") != 0) {
        fprintf(stderr, "vdc_ctrl_app: --device-key: parameter sets come over the classic CAN buses (--transport can)\n");
        return 2;
    }
    if (store_path != NULL && key_path == NULL) {
        fprintf(stderr, "vdc_ctrl_app: --param-store keeps the sets that come over the bus: it needs --device-key\n");
        return 2;
    }
    if (persist_path != NULL && key_path != NULL) {
        fprintf(stderr, "vdc_ctrl_app: --persist restores the learnt state of --params' set: not with --device-key\n");
        return 2;
    }
    if (params != NULL && app_init(&app, params, dt) != 0) {
        return 2;
    }
    if (key_path != NULL) {
        if (params_over_can(&pp, &app, &check, &set, dt, key_path, store_path) != 0) return 2;
        o.params = &pp;
    }
    if (strcmp(timeout_stop, "hold") == 0) app.timeout_stop = APP_TIMEOUT_HOLD;
    else if (strcmp(timeout_stop, "ramp") == 0) app.timeout_stop = APP_TIMEOUT_RAMP;
    else if (strcmp(timeout_stop, "zero") == 0) app.timeout_stop = APP_TIMEOUT_ZERO;
    else {
        fprintf(stderr, "vdc_ctrl_app: --timeout-stop %s: hold, ramp or zero\n", timeout_stop);
        return 2;
    }
    if (persist_path != NULL) {
        char msg[256];
        if (persist_file_open(&store, persist_path, &app.p) != 0) {
            fprintf(stderr, "vdc_ctrl_app: cannot open the state store %s: %s\n", persist_path, strerror(errno));
            return 2;
        }
        persist_file_restore(&store, &app.p, &app.c, msg, sizeof msg);
        fprintf(stderr, "vdc_ctrl_app: %s: %s\n", persist_path, msg);
        if (persist_file_start(&store) != 0) {
            fprintf(stderr, "vdc_ctrl_app: cannot start the state store's writer\n");
            return 2;
        }
        app.persist_hook = on_persist;
        app.persist_ctx = &store;
        app.persist_period_us = 1000000u; /* at most once per second */
        app.persist_seq = store.seq;
    }
    rt_setup(rt_priority, cpu);
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    if (strcmp(transport, "lcm") == 0) {
        rc = link_lcm_run(&app, &o, &g_stop);
    } else if (strcmp(transport, "can") == 0 || strcmp(transport, "canfd") == 0) {
        o.can_fd = strcmp(transport, "canfd") == 0;
        if (o.can_fd && VDC_MAX_DOF < 7) {
            fprintf(stderr, "vdc_ctrl_app: --transport canfd: its frames carry 7 joints per arm, this build's preset "
                            "(%s) has %d\n", VDC_PRESET_NAME, VDC_MAX_DOF);
            return 2;
        }
        rc = link_can_run(&app, &o, &g_stop);
    } else {
        fprintf(stderr, "vdc_ctrl_app: unknown transport %s (lcm, can or canfd)\n", transport);
        return 2;
    }
    fprintf(stderr, "vdc_ctrl_app: stopped; accepted %lld states, rejected %lld (decode %lld, dof %lld, stale %lld, frame %lld), "
                    "control faults %lld, timeouts %lld, restarts %lld, cycle max %lld ns\n",
            (long long)app.link.rx_ok,
            (long long)(app.link.rx_bad_decode + app.link.rx_bad_dof + app.link.rx_stale + app.link.rx_bad_frame),
            (long long)app.link.rx_bad_decode, (long long)app.link.rx_bad_dof, (long long)app.link.rx_stale,
            (long long)app.link.rx_bad_frame, (long long)app.link.ctrl_faults, (long long)app.link.timeouts,
            (long long)app.link.restarts, (long long)app.link.cycle_ns_max);
    if (app.link.takeovers > 0 || app.link.rx_wait_applied > 0) {
        fprintf(stderr, "vdc_ctrl_app: took over a running plant %lld time(s), last at cycle %lld from the torque it "
                        "applied (held %lld periods, -1: 16 or more); %lld first states waited for that torque\n",
                (long long)app.link.takeovers, (long long)app.link.takeover_cycle, (long long)app.link.takeover_held,
                (long long)app.link.rx_wait_applied);
    }
    if (persist_path != NULL) {
        persist_file_close(&store);
        fprintf(stderr, "vdc_ctrl_app: %s: %lld states stored (%lld failed)\n", persist_path, store.stores, store.store_errors);
    }
    return rc;
}
