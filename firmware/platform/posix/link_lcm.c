/* LCM transport: lcm-gen's C types (no pub/sub code in them) and liblcm.
 * The states come in on --lcm-url; commands, diagnostics and link status go
 * out on --lcm-url-out when it names another group (by default the same
 * one). Two groups spare each process the multicast loopback of its own
 * messages: with one group every process receives everything it publishes.
 *
 * Receiving (--lcm-rx): liblcm (default: lcm_handle, behind liblcm's receive
 * thread and its notify pipe, two thread wake-ups per message), or direct:
 * this thread reads the group's UDP packets itself (LCM's short-message
 * format LC02: magic, sequence number, channel, NUL, payload), one wake-up.
 * Publishing always goes through liblcm. */
#ifndef _GNU_SOURCE /* C++ compilers define it (the fixed-point build) */
#define _GNU_SOURCE /* ppoll */
#endif
#include <arpa/inet.h>
#include <errno.h>
#include <lcm/lcm.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "app_msgs.h"
#include "app_link.h"

/* how long a wake-up that brought several states waits for the rest of a burst [us] */
#define LCM_SETTLE_US 100

typedef struct {
    app_t *a;
    lcm_t *lcm;
    lcm_t *out; /* publishing: lcm, or a second group */
    char ch_cmd[64], ch_diag[64], ch_link[64];
    int64_t last_valid_us;
    uint8_t buf[8192];
    int sock;             /* --lcm-rx direct: the state group's socket, -1 otherwise */
    int64_t last_rx_ns;   /* when the last state came in (CLOCK_MONOTONIC) */
    char ch_state[64];
    uint8_t pkt[65536];
} lcm_ctx_t;

static void publish_cmd(lcm_ctx_t *x, const app_cmd_t *c, int with_diag)
{
    dualarm_command_t cm;
    dualarm_link_status_t ls;
    int n;
    app_cmd_to_msg(c, &cm);
    n = dualarm_command_t_encode(x->buf, 0, (int)sizeof x->buf, &cm);
    if (n > 0) lcm_publish(x->out, x->ch_cmd, x->buf, (unsigned)n);
    if (with_diag) {
        static dualarm_diagnostics_t dm;
        app_diag_to_msg(x->a, c->cycle, &dm);
        n = dualarm_diagnostics_t_encode(x->buf, 0, (int)sizeof x->buf, &dm);
        if (n > 0) lcm_publish(x->out, x->ch_diag, x->buf, (unsigned)n);
    }
    app_link_to_msg(x->a, &ls);
    ls.utime = c->cycle * x->a->dt_us;
    n = dualarm_link_status_t_encode(x->buf, 0, (int)sizeof x->buf, &ls);
    if (n > 0) lcm_publish(x->out, x->ch_link, x->buf, (unsigned)n);
}

/* decode one state message and offer it; the newest of a wake-up runs in run_pending */
static void on_state_bytes(lcm_ctx_t *x, const void *data, int size)
{
    dualarm_plant_state_t msg;
    app_state_t s;
    /* wrong fingerprint, truncated or over-long data: decode fails or does not consume everything */
    if (dualarm_plant_state_t_decode(data, 0, size, &msg) != size) {
        x->a->link.rx_bad_decode++;
        return;
    }
    app_state_from_msg(&msg, &s);
    app_arrived(x->a);
    app_offer(x->a, &s);
}

static void run_pending(lcm_ctx_t *x)
{
    app_cmd_t c;
    switch (app_run_pending(x->a, &c)) {
    case 1:
        x->last_valid_us = app_now_us();
        publish_cmd(x, &c, 1);
        break;
    case 2:
        x->last_valid_us = app_now_us();
        publish_cmd(x, &c, 0);
        break;
    default:
        break;
    }
}

static void on_state(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    on_state_bytes((lcm_ctx_t *)user, rbuf->data, (int)rbuf->data_size);
}

/* "udpm://A.B.C.D:PORT?..." -> a non-blocking socket bound to the port and joined to the group */
static int open_group(const char *url)
{
    char host[64];
    const char *p = strstr(url, "://"), *c;
    struct sockaddr_in addr;
    struct ip_mreq mreq;
    int fd, one = 1, rcvbuf = 4 << 20;
    size_t n;
    if (strncmp(url, "udpm", 4) != 0 || p == NULL || (c = strchr(p + 3, ':')) == NULL) return -1;
    n = (size_t)(c - (p + 3));
    if (n == 0 || n >= sizeof host) return -1;
    memcpy(host, p + 3, n);
    host[n] = '\0';
    memset(&addr, 0, sizeof addr);
    addr.sin_family = AF_INET;
    addr.sin_port = htons((uint16_t)atoi(c + 1));
    if (inet_pton(AF_INET, host, &addr.sin_addr) != 1) return -1;
    fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) return -1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    mreq.imr_multiaddr = addr.sin_addr;
    mreq.imr_interface.s_addr = htonl(INADDR_ANY);
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) != 0 ||
        setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* --lcm-rx direct: wait up to timeout_ms for packets and handle all that are there; 1 if any, 0 if none.
 * With --expect-spin-us S the next state is expected one period after the last: sleep until S before
 * that, then poll without sleeping until S after it (a sleeping thread wakes late on a busy machine). */
static int direct_handle(lcm_ctx_t *x, int timeout_ms, int expect_spin_us)
{
    struct pollfd p;
    int got = 0, ready = 0;
    p.fd = x->sock;
    p.events = POLLIN;
    p.revents = 0;
    if (expect_spin_us > 0 && x->last_rx_ns > 0) {
        const int64_t spin = (int64_t)expect_spin_us * 1000;
        const int64_t t_spin = x->last_rx_ns + x->a->dt_us * 1000 - spin;
        int64_t now = mono_ns();
        if (now < t_spin) {
            struct timespec ts;
            ts.tv_sec = (time_t)((t_spin - now) / 1000000000);
            ts.tv_nsec = (long)((t_spin - now) % 1000000000);
            ready = ppoll(&p, 1, &ts, NULL) > 0;
        }
        while (!ready && (now = mono_ns()) < t_spin + 2 * spin) {
            struct timespec zero = {0, 0};
            ready = ppoll(&p, 1, &zero, NULL) > 0;
        }
    }
    if (!ready && poll(&p, 1, timeout_ms) <= 0) return 0;
    for (;;) {
        const ssize_t n = recv(x->sock, x->pkt, sizeof x->pkt - 1, MSG_DONTWAIT);
        const uint8_t *b = x->pkt;
        const char *nul;
        size_t off;
        if (n < 0) {
            /* more than one state in this wake-up: a burst may still be arriving (a sender that works through
             * its queue); the wake-up lasts until the socket has been quiet for LCM_SETTLE_US */
            struct timespec settle = {0, LCM_SETTLE_US * 1000L};
            if (x->a->arrivals > 1 && ppoll(&p, 1, &settle, NULL) > 0) continue;
            break;
        }
        got = 1;
        x->pkt[n] = 0;
        nul = n > 8 ? (const char *)memchr(b + 8, 0, (size_t)n - 8) : NULL;
        if (n < 8 || nul == NULL || b[0] != 'L' || b[1] != 'C' || b[2] != '0' || b[3] != '2') {
            x->a->link.rx_bad_decode++; /* not an LCM short message (or a fragment: none of ours is one) */
            continue;
        }
        if (strcmp((const char *)(b + 8), x->ch_state) != 0) continue; /* another channel */
        off = (size_t)((const uint8_t *)nul - b) + 1u;
        x->last_rx_ns = mono_ns();
        on_state_bytes(x, b + off, (int)((size_t)n - off));
    }
    run_pending(x);
    return got;
}

int link_lcm_run(app_t *a, const link_opts_t *o, volatile sig_atomic_t *stop)
{
    static lcm_ctx_t x;
    char ch_state[64];
    int64_t start_us, last_timeout_us = 0;
    memset(&x, 0, sizeof x);
    x.a = a;
    x.lcm = lcm_create(o->lcm_url);
    if (x.lcm == NULL) {
        fprintf(stderr, "vdc_ctrl_app: cannot open LCM at %s\n", o->lcm_url);
        return 1;
    }
    x.out = x.lcm;
    if (o->lcm_url_out != NULL && strcmp(o->lcm_url_out, o->lcm_url) != 0) {
        x.out = lcm_create(o->lcm_url_out);
        if (x.out == NULL) {
            fprintf(stderr, "vdc_ctrl_app: cannot open LCM at %s\n", o->lcm_url_out);
            lcm_destroy(x.lcm);
            return 1;
        }
    }
    snprintf(ch_state, sizeof ch_state, "%sSTATE", o->prefix);
    snprintf(x.ch_state, sizeof x.ch_state, "%sSTATE", o->prefix);
    x.sock = -1;
    if (o->lcm_rx != NULL && strcmp(o->lcm_rx, "direct") == 0) {
        x.sock = open_group(o->lcm_url);
        if (x.sock < 0) {
            fprintf(stderr, "vdc_ctrl_app: --lcm-rx direct cannot join the group of %s: %s\n", o->lcm_url, strerror(errno));
            return 1;
        }
    } else if (o->lcm_rx != NULL && strcmp(o->lcm_rx, "liblcm") != 0) {
        fprintf(stderr, "vdc_ctrl_app: --lcm-rx %s: direct or liblcm\n", o->lcm_rx);
        return 2;
    }
    snprintf(x.ch_cmd, sizeof x.ch_cmd, "%sCOMMAND", o->prefix);
    snprintf(x.ch_diag, sizeof x.ch_diag, "%sDIAG", o->prefix);
    snprintf(x.ch_link, sizeof x.ch_link, "%sLINK", o->prefix);
    if (x.sock < 0) lcm_subscribe(x.lcm, ch_state, on_state, &x);
    fprintf(stderr, "vdc_ctrl_app: LCM: receives the states %s on %s, publishes on %s\n",
            x.sock >= 0 ? "directly (its own socket)" : "with liblcm", o->lcm_url,
            o->lcm_url_out != NULL ? o->lcm_url_out : o->lcm_url);
    start_us = app_now_us();
    x.last_valid_us = start_us;
    while (!*stop) {
        int r;
        if (x.sock >= 0) {
            r = direct_handle(&x, o->timeout_ms, o->expect_spin_us);
        } else {
            r = lcm_handle_timeout(x.lcm, o->timeout_ms);
            while (r > 0 && lcm_handle_timeout(x.lcm, 0) > 0) {
                /* drain what liblcm has queued: only the newest state runs */
            }
            run_pending(&x);
        }
        const int64_t now = app_now_us();
        if (r < 0) {
            if (*stop) {
                break; /* interrupted by SIGTERM / SIGINT */
            }
            fprintf(stderr, "vdc_ctrl_app: lcm_handle_timeout failed; retrying\n");
            continue;
        }
        {
            app_cmd_t c;
            if (app_check_timeout(a, now, x.last_valid_us, &last_timeout_us, o->timeout_ms, &c)) {
                publish_cmd(&x, &c, 0);
            }
        }
        if (o->idle_exit_s > 0.0 && (double)(now - x.last_valid_us) * 1e-6 > o->idle_exit_s) {
            break;
        }
    }
    if (x.sock >= 0) close(x.sock);
    if (x.out != x.lcm) lcm_destroy(x.out);
    lcm_destroy(x.lcm);
    return 0;
}
