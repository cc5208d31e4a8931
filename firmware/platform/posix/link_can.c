/*
 * CAN transport: two classic-CAN buses at 1 Mbit/s (bus a: arm a and the
 * contact force; bus b: arm b), frames of firmware/can/dualarm_vdc.dbc,
 * packed and unpacked by the code cantools generates from it (build/can).
 *
 * On a PC without a CAN adapter the controller plays the adapter: for each
 * bus it opens a pseudo-terminal and speaks the slcan (Lawicel) protocol on
 * it, so the plant host attaches with python-can's `slcan` interface to
 * DIR/can0 and DIR/can1 (symbolic links to the terminals). A port to a board
 * replaces slcan_* below by the board's CAN driver; the frame handling stays.
 *
 * Per cycle the plant sends SYNC, JQ, JQD and WRIST on each bus; a cycle is
 * complete when all eight frames carry a valid CRC and the same alive counter
 * and both SYNC frames the same cycle counter. Then the control law runs and
 * CMD_A / CMD_B answer (with that alive counter); STATUS_A follows every 10th
 * cycle and whenever the status is not 0. A frame with a bad CRC, or of
 * another cycle while a set is incomplete, is rejected (rx_bad_frame) and
 * the incomplete set is dropped.
 *
 * With --device-key (link_opts_t.params) the set comes over bus a as on a
 * board (param_rx.h): PARAM_MAINT, PARAM_DATA and PARAM_END in, PARAM_ACK and
 * PARAM_MSG out. The law answers states only while a set runs and no
 * maintenance is granted; before that, state frames are ignored and no
 * watchdog command goes out (there is no law whose output it would hold).
 *
 * --transport canfd: one CAN FD bus (DIR/can0) with the frames of
 * firmware/can/dualarm_vdc_fd.dbc (can_fd.h): STATE_FD_A and STATE_FD_B a
 * cycle, 7 joints and the 6-D wrench of an arm each, answered by CMD_FD_A,
 * CMD_FD_B and STATUS_FD; slcan's FD lines ('b', 'd') carry them.
 */
#ifndef _GNU_SOURCE /* C++ compilers define it (the fixed-point build) */
#define _GNU_SOURCE /* cfmakeraw, ppoll */
#endif
#include <errno.h>
#include <fcntl.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "app_link.h"
#include "app_msgs.h"
#include "can_fd.h"
#include "can_rx.h"
#include "dualarm_run_info_t.h"

#define NBUS 2

typedef struct {
    int fd;
    char line[160]; /* an FD line of 64 bytes is 133 characters */
    int len;
    int open; /* the host sent "O" */
} slcan_t;

typedef struct {
    app_t *a;
    slcan_t bus[NBUS];
    int nbus;        /* 2 classic buses, or 1 FD bus */
    int can_fd;
    can_rx_t rx;
    can_fd_rx_t rx_fd;
    lcm_eventlog_t *diag_log;
    char ch_diag[64], ch_link[64];
    int64_t last_valid_us;
    int64_t last_set_ns; /* when the last complete frame set came in (CLOCK_MONOTONIC) */
    int64_t diag_writes, diag_write_ns_max, diag_writes_over_1ms; /* the cycle thread's time in write_diag */
    link_params_t *params; /* NULL: the set of --params runs */
} can_ctx_t;

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* ------------------------------------------------------------ slcan */
static int slcan_open(slcan_t *s, const char *link_path)
{
    const char *name;
    struct termios t;
    s->fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (s->fd < 0 || grantpt(s->fd) != 0 || unlockpt(s->fd) != 0 || (name = ptsname(s->fd)) == NULL) {
        fprintf(stderr, "vdc_ctrl_app: cannot create a pseudo-terminal: %s\n", strerror(errno));
        return -1;
    }
    if (tcgetattr(s->fd, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(s->fd, TCSANOW, &t);
    }
    fcntl(s->fd, F_SETFL, fcntl(s->fd, F_GETFL) | O_NONBLOCK);
    unlink(link_path);
    if (symlink(name, link_path) != 0) {
        fprintf(stderr, "vdc_ctrl_app: cannot link %s to %s: %s\n", link_path, name, strerror(errno));
        return -1;
    }
    s->len = 0;
    s->open = 0;
    return 0;
}

static void slcan_write(slcan_t *s, const char *str, size_t n)
{
    size_t off = 0;
    while (off < n) {
        const ssize_t w = write(s->fd, str + off, n - off);
        if (w > 0) {
            off += (size_t)w;
        } else if (w < 0 && errno != EAGAIN && errno != EINTR) {
            return; /* the other side is gone: drop */
        } else {
            struct pollfd p = {s->fd, POLLOUT, 0};
            (void)poll(&p, 1, 10);
        }
    }
}

static void slcan_send(slcan_t *s, uint32_t id, const uint8_t d[8])
{
    char buf[32];
    const int n = slcan_format_frame(buf, id, d);
    slcan_write(s, buf, (size_t)n);
}

static void write_diag_now(can_ctx_t *x, int64_t cycle, int with_diag);

static void write_diag(can_ctx_t *x, int64_t cycle, int with_diag)
{
    int64_t t0, dt;
    if (x->diag_log == NULL) return;
    t0 = mono_ns();
    write_diag_now(x, cycle, with_diag);
    dt = mono_ns() - t0;
    x->diag_writes++;
    if (dt > x->diag_write_ns_max) x->diag_write_ns_max = dt;
    if (dt > 1000000) x->diag_writes_over_1ms++;
}

static void write_diag_now(can_ctx_t *x, int64_t cycle, int with_diag)
{
    static uint8_t buf[8192];
    lcm_eventlog_event_t ev;
    int n;
    memset(&ev, 0, sizeof ev);
    ev.timestamp = app_now_us();
    if (with_diag) {
        static dualarm_diagnostics_t dm;
        app_diag_to_msg(x->a, cycle, &dm);
        n = dualarm_diagnostics_t_encode(buf, 0, (int)sizeof buf, &dm);
        if (n > 0) {
            ev.channel = x->ch_diag;
            ev.channellen = (int32_t)strlen(x->ch_diag);
            ev.data = buf;
            ev.datalen = n;
            lcm_eventlog_write_event(x->diag_log, &ev);
        }
    }
    {
        dualarm_link_status_t ls;
        app_link_to_msg(x->a, &ls);
        ls.utime = cycle * x->a->dt_us;
        n = dualarm_link_status_t_encode(buf, 0, (int)sizeof buf, &ls);
        if (n > 0) {
            ev.channel = x->ch_link;
            ev.channellen = (int32_t)strlen(x->ch_link);
            ev.data = buf;
            ev.datalen = n;
            lcm_eventlog_write_event(x->diag_log, &ev);
        }
    }
    /* whole events on disk every cycle: a killed process (the restart fault) leaves no torn event
     * for the next one to append after */
    fflush(x->diag_log->f);
}

/* the diag log's first event from this process (a restarted one appends its own): who, which version */
static void write_run_info(can_ctx_t *x, const char *prefix)
{
    static uint8_t buf[256];
    char ch[64];
    dualarm_run_info_t info;
    lcm_eventlog_event_t ev;
    int n;
    info.utime = app_now_us(); /* the log's clock, as every event after it */
    info.version = (char *)vdc_version();
    info.writer = (char *)"vdc_ctrl_app";
    n = dualarm_run_info_t_encode(buf, 0, (int)sizeof buf, &info);
    if (n <= 0) return;
    snprintf(ch, sizeof ch, "%sRUN", prefix);
    memset(&ev, 0, sizeof ev);
    ev.timestamp = info.utime;
    ev.channel = ch;
    ev.channellen = (int32_t)strlen(ch);
    ev.data = buf;
    ev.datalen = n;
    lcm_eventlog_write_event(x->diag_log, &ev);
    fflush(x->diag_log->f);
}

static void send_cmd(can_ctx_t *x, const app_cmd_t *c)
{
    uint32_t id[3];
    int bus[3], i;
    if (x->can_fd) {
        static uint8_t fd[3][CAN_FD_MAX_LEN];
        int len[3];
        char buf[160];
        const int n = can_fd_tx_command(c, id, len, fd);
        for (i = 0; i < n; ++i) {
            const int m = slcan_format_fd_frame(buf, id[i], fd[i], len[i]);
            if (m > 0) slcan_write(&x->bus[0], buf, (size_t)m);
        }
    } else {
        uint8_t d[3][8];
        const int n = can_tx_command(c, id, bus, d);
        for (i = 0; i < n; ++i) {
            slcan_send(&x->bus[bus[i]], id[i], d[i]);
        }
    }
}

/* a PARAM_* frame of bus a: the parameter path's answer on bus a; a new set starts a new run's link */
static void on_param_frame(can_ctx_t *x, uint32_t id, const uint8_t *d, int dlc)
{
    link_params_t *pp = x->params;
    prx_reply_t r;
    uint32_t ids[PAPP_REPLY_FRAMES];
    uint8_t fr[PAPP_REPLY_FRAMES][8];
    int i, n;
    if (!param_rx_frame(&pp->rx, id, d, dlc, &r)) return;
    n = param_app_reply(&r, ids, fr, PAPP_REPLY_FRAMES);
    for (i = 0; i < n; ++i) {
        slcan_send(&x->bus[0], ids[i], fr[i]);
    }
    if (r.code == PRX_ACCEPTED) {
        can_rx_reset(&x->rx);
        x->last_valid_us = app_now_us();
        x->last_set_ns = 0;
        fprintf(stderr, "vdc_ctrl_app: parameter set version %u accepted\n", (unsigned)pp->rx.version);
    } else if (r.code == PRX_MAINT_GRANTED || r.code == PRX_MAINT_LEFT) {
        fprintf(stderr, "vdc_ctrl_app: %s\n", r.code == PRX_MAINT_GRANTED ? "maintenance" : "maintenance left");
    } else if (r.msg != NULL) {
        fprintf(stderr, "vdc_ctrl_app: parameter path: code %u: %s\n", (unsigned)r.code, r.msg);
    }
}

/* 1 when the law takes states: always, or with a parameter path while a set runs outside maintenance */
static int law_runs(const can_ctx_t *x)
{
    return x->params == NULL || (x->params->app.running && !x->params->rx.maintenance);
}

static void on_frame(can_ctx_t *x, int b, uint32_t id, const uint8_t *d, int dlc)
{
    app_state_t s;
    int done;
    if (x->params != NULL && b == 0 && param_rx_owns(id)) {
        on_param_frame(x, id, d, dlc);
        return;
    }
    if (!law_runs(x)) return;
    if (b == 0 && id == (x->can_fd ? 0x140u : 0x100u)) {
        app_arrived(x->a); /* one cycle's first frame on bus a (FD: STATE_A, classic: SYNC_A) */
    }
    done = x->can_fd ? can_fd_rx_frame(&x->rx_fd, &x->a->link, id, d, dlc, &s)
                               : can_rx_frame(&x->rx, &x->a->link, b, id, d, dlc, &s);
    if (!done) return;
    s.utime = s.cycle * x->a->dt_us;
    if (x->params != NULL) param_app_note_rest(&x->params->app, &s);
    app_offer(x->a, &s); /* the newest complete set of this wake-up runs in run_pending */
}

static void run_pending(can_ctx_t *x)
{
    app_cmd_t c;
    switch (app_run_pending(x->a, &c)) {
    case 1:
        x->last_valid_us = app_now_us();
        x->last_set_ns = mono_ns();
        send_cmd(x, &c);
        write_diag(x, c.cycle, 1);
        break;
    case 2:
        x->last_valid_us = app_now_us();
        send_cmd(x, &c);
        break;
    default:
        break;
    }
}

static void pump(can_ctx_t *x, int b)
{
    slcan_t *s = &x->bus[b];
    char buf[512];
    ssize_t n;
    while ((n = read(s->fd, buf, sizeof buf)) > 0) {
        ssize_t i;
        for (i = 0; i < n; ++i) {
            const char ch = buf[i];
            if (ch == '\r') {
                uint32_t id = 0;
                uint8_t d[CAN_FD_MAX_LEN];
                int dlc = 0;
                const int r = x->can_fd ? slcan_parse_fd_line(s->line, s->len, &id, &dlc, d)
                                        : slcan_parse_line(s->line, s->len, &id, &dlc, d);
                if (r == 0 && s->len > 0) {
                    if (s->line[0] == 'O') s->open = 1;
                    if (s->line[0] == 'C') s->open = 0;
                    slcan_write(s, "\r", 1); /* S8, O, C, L, V, ...: acknowledged */
                }
                s->len = 0;
                if (r > 0) {
                    on_frame(x, b, id, d, dlc);
                } else if (r < 0) {
                    x->a->link.rx_bad_decode++;
                }
            } else if (s->len < (int)sizeof s->line - 1) {
                s->line[s->len++] = ch;
            } else {
                s->len = 0; /* over-long line: dropped */
                x->a->link.rx_bad_decode++;
            }
        }
    }
}

/* --expect-spin-us S: the next frame set is due one period after the last; sleep until S before that,
 * then poll without sleeping until S after it (a sleeping thread wakes late on a busy PC). 1 if a bus
 * became readable meanwhile (p[].revents set), 0 to fall back to poll(). */
static int expect_spin(can_ctx_t *x, struct pollfd *p, int spin_us)
{
    const int64_t spin = (int64_t)spin_us * 1000;
    const int64_t t_spin = x->last_set_ns + x->a->dt_us * 1000 - spin;
    int64_t now = mono_ns();
    if (spin_us <= 0 || x->last_set_ns == 0) return 0;
    if (now < t_spin) {
        struct timespec ts;
        ts.tv_sec = (time_t)((t_spin - now) / 1000000000);
        ts.tv_nsec = (long)((t_spin - now) % 1000000000);
        if (ppoll(p, (nfds_t)x->nbus, &ts, NULL) > 0) return 1;
    }
    while (mono_ns() < t_spin + 2 * spin) {
        struct timespec zero = {0, 0};
        if (ppoll(p, (nfds_t)x->nbus, &zero, NULL) > 0) return 1;
    }
    return 0;
}

int link_can_run(app_t *a, const link_opts_t *o, volatile sig_atomic_t *stop)
{
    static can_ctx_t x;
    char path[512];
    int b;
    int64_t last_timeout_us = 0;
    if (o->can_dir == NULL) {
        fprintf(stderr, "vdc_ctrl_app: --transport can needs --can-link DIR\n");
        return 2;
    }
    memset(&x, 0, sizeof x);
    x.a = a;
    x.can_fd = o->can_fd;
    x.nbus = o->can_fd ? 1 : NBUS;
    x.params = o->params;
    can_rx_reset(&x.rx);
    can_fd_rx_reset(&x.rx_fd);
    for (b = 0; b < x.nbus; ++b) {
        snprintf(path, sizeof path, "%s/can%d", o->can_dir, b);
        if (slcan_open(&x.bus[b], path) != 0) return 1;
    }
    if (o->diag_log != NULL) {
        x.diag_log = lcm_eventlog_create(o->diag_log, "a");
        if (x.diag_log == NULL) {
            fprintf(stderr, "vdc_ctrl_app: cannot write %s\n", o->diag_log);
            return 1;
        }
        write_run_info(&x, o->prefix);
    }
    snprintf(x.ch_diag, sizeof x.ch_diag, "%sDIAG", o->prefix);
    snprintf(x.ch_link, sizeof x.ch_link, "%sLINK", o->prefix);
    x.last_valid_us = app_now_us();
    while (!*stop) {
        struct pollfd p[NBUS];
        int64_t now;
        for (b = 0; b < x.nbus; ++b) {
            p[b].fd = x.bus[b].fd;
            p[b].events = POLLIN;
            p[b].revents = 0;
        }
        if (!expect_spin(&x, p, o->expect_spin_us) && poll(p, (nfds_t)x.nbus, o->timeout_ms) < 0 && errno != EINTR) break;
        for (b = 0; b < x.nbus; ++b) {
            if (p[b].revents & POLLIN) pump(&x, b);
        }
        run_pending(&x);
        now = app_now_us();
        {
            app_cmd_t c;
            if (!law_runs(&x)) {
                x.last_valid_us = now; /* no law: no watchdog (and the wait for a set is not idle) */
            } else if (app_check_timeout(a, now, x.last_valid_us, &last_timeout_us, o->timeout_ms, &c)) {
                send_cmd(&x, &c);
                write_diag(&x, c.cycle, 0);
            }
        }
        if (o->idle_exit_s > 0.0 && (double)(now - x.last_valid_us) * 1e-6 > o->idle_exit_s) break;
    }
    for (b = 0; b < x.nbus; ++b) {
        snprintf(path, sizeof path, "%s/can%d", o->can_dir, b);
        unlink(path);
        close(x.bus[b].fd);
    }
    if (x.diag_log != NULL) {
        lcm_eventlog_destroy(x.diag_log);
        fprintf(stderr, "vdc_ctrl_app: diag log: %lld writes, longest %lld us, %lld over 1 ms\n", (long long)x.diag_writes,
                (long long)(x.diag_write_ns_max / 1000), (long long)x.diag_writes_over_1ms);
    }
    return 0;
}
