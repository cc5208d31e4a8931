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
 */
#define _DEFAULT_SOURCE /* cfmakeraw */
#define _XOPEN_SOURCE 700
#include <errno.h>
#include <fcntl.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "app_link.h"
#include "app_msgs.h"
#include "can_crc.h"
#include "dualarm_vdc.h"

#define NBUS 2

typedef struct {
    int fd;
    char line[128];
    int len;
    int open; /* the host sent "O" */
} slcan_t;

typedef struct {
    uint32_t have;          /* bit 0 SYNC, 1 JQ, 2 JQD, 3 WRIST */
    int alive;
    uint32_t cycle;
    float contact;
    float q[3], qd[3], w[3];
} bus_set_t;

typedef struct {
    app_t *a;
    slcan_t bus[NBUS];
    bus_set_t set[NBUS];
    lcm_eventlog_t *diag_log;
    char ch_diag[64], ch_link[64];
    int64_t last_valid_us;
} can_ctx_t;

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
    static const char hex[] = "0123456789ABCDEF";
    char buf[32];
    int i, n = 0;
    buf[n++] = 't';
    buf[n++] = hex[(id >> 8) & 0xF];
    buf[n++] = hex[(id >> 4) & 0xF];
    buf[n++] = hex[id & 0xF];
    buf[n++] = '8';
    for (i = 0; i < 8; ++i) {
        buf[n++] = hex[d[i] >> 4];
        buf[n++] = hex[d[i] & 0xF];
    }
    buf[n++] = '\r';
    slcan_write(s, buf, (size_t)n);
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

/* one line from the host: a command (answered with CR) or a standard data frame */
static int slcan_parse(slcan_t *s, const char *l, int n, uint32_t *id, uint8_t d[8])
{
    int i, dlc;
    if (n == 0) return 0;
    if (l[0] != 't') {
        if (l[0] == 'O') s->open = 1;
        if (l[0] == 'C') s->open = 0;
        slcan_write(s, "\r", 1); /* S8, O, C, L, V, ...: acknowledged */
        return 0;
    }
    if (n < 5) return -1;
    *id = 0;
    for (i = 1; i <= 3; ++i) {
        const int v = hexval(l[i]);
        if (v < 0) return -1;
        *id = (*id << 4) | (uint32_t)v;
    }
    dlc = hexval(l[4]);
    if (dlc != 8 || n != 5 + 16) return -1; /* every frame of the DBC has 8 bytes */
    for (i = 0; i < 8; ++i) {
        const int hi = hexval(l[5 + 2 * i]), lo = hexval(l[6 + 2 * i]);
        if (hi < 0 || lo < 0) return -1;
        d[i] = (uint8_t)(hi * 16 + lo);
    }
    return 1;
}

/* ------------------------------------------------------------ frames */
static int frame_ok(uint32_t id, const uint8_t d[8])
{
    return can_crc8(id, d) == d[7];
}

static void frame_seal(uint32_t id, uint8_t d[8])
{
    d[7] = can_crc8(id, d);
}

static int alive_of(const uint8_t d[8])
{
    return (d[6] >> 4) & 0xF;
}

/* A signed physical signal's most negative raw value means "signal not
 * available" (SNA, as the DBC's comments say): decoded as NaN, so the control
 * law's input check rejects it and names the field. */
static float sna16(int16_t raw, float value) { return raw == INT16_MIN ? NAN : value; }
static float sna17(int32_t raw, float value) { return raw == -65536 ? NAN : value; }

/* round to nearest before the generated encoders, which truncate */
static float rnd(float v, float scale)
{
    return v + (v >= 0.0f ? 0.5f : -0.5f) * scale;
}

static void reject(can_ctx_t *x, int b)
{
    x->a->link.rx_bad_frame++;
    memset(&x->set[b], 0, sizeof x->set[b]);
}

static void on_frame(can_ctx_t *x, int b, uint32_t id, const uint8_t d[8])
{
    bus_set_t *s = &x->set[b];
    const uint32_t base = b == 0 ? 0x100u : 0x200u;
    int slot;
    if (id == base) slot = 0;
    else if (id == base + 0x20u) slot = 1;
    else if (id == base + 0x21u) slot = 2;
    else if (id == base + 0x30u) slot = 3;
    else return; /* not for the controller */
    if (!frame_ok(id, d)) {
        reject(x, b);
        return;
    }
    if (s->have != 0u && alive_of(d) != s->alive) {
        reject(x, b); /* a frame of another cycle: the incomplete set is dropped, this frame starts a new one */
    }
    s->alive = alive_of(d);
    if (slot == 0) {
        struct dualarm_vdc_sync_a_t m;
        dualarm_vdc_sync_a_unpack(&m, d, 8); /* SYNC_A and SYNC_B share the layout */
        s->cycle = m.cycle;
        s->contact = sna16(m.contact_force, dualarm_vdc_sync_a_contact_force_decode(m.contact_force));
    } else if (slot == 1) {
        struct dualarm_vdc_jq_a_t m;
        dualarm_vdc_jq_a_unpack(&m, d, 8);
        s->q[0] = sna17(m.q1, dualarm_vdc_jq_a_q1_decode(m.q1));
        s->q[1] = sna17(m.q2, dualarm_vdc_jq_a_q2_decode(m.q2));
        s->q[2] = sna17(m.q3, dualarm_vdc_jq_a_q3_decode(m.q3));
    } else if (slot == 2) {
        struct dualarm_vdc_jqd_a_t m;
        dualarm_vdc_jqd_a_unpack(&m, d, 8);
        s->qd[0] = sna17(m.qd1, dualarm_vdc_jqd_a_qd1_decode(m.qd1));
        s->qd[1] = sna17(m.qd2, dualarm_vdc_jqd_a_qd2_decode(m.qd2));
        s->qd[2] = sna17(m.qd3, dualarm_vdc_jqd_a_qd3_decode(m.qd3));
    } else {
        struct dualarm_vdc_wrist_a_t m;
        dualarm_vdc_wrist_a_unpack(&m, d, 8);
        s->w[0] = sna16(m.fx, dualarm_vdc_wrist_a_fx_decode(m.fx));
        s->w[1] = sna16(m.fy, dualarm_vdc_wrist_a_fy_decode(m.fy));
        s->w[2] = sna16(m.mz, dualarm_vdc_wrist_a_mz_decode(m.mz));
    }
    s->have |= 1u << slot;
}

static void write_diag(can_ctx_t *x, int64_t cycle, int with_diag)
{
    static uint8_t buf[8192];
    lcm_eventlog_event_t ev;
    int n;
    if (x->diag_log == NULL) return;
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
}

static int mode_of(int32_t status)
{
    if (status == 0) return 0;
    if (status == APP_ERR_TIMEOUT) return 1;
    if (status == (int32_t)VDC_ERR_INPUT_NONFINITE || status == (int32_t)VDC_ERR_INPUT_RANGE) return 2;
    return 3;
}

static void send_cmd(can_ctx_t *x, const app_cmd_t *c)
{
    int b, j;
    const int alive = (int)(c->cycle & 0xF);
    for (b = 0; b < NBUS; ++b) {
        struct dualarm_vdc_cmd_a_t m;
        uint8_t d[8];
        float t[3];
        const uint32_t id = b == 0 ? 0x110u : 0x210u;
        for (j = 0; j < 3; ++j) {
            /* range check before encoding: the torque limit (300 N m) lies inside the DBC's +-327 N m */
            t[j] = (float)c->tau[b][j];
            if (!dualarm_vdc_cmd_a_tau1_is_in_phys_range(t[j]) || t[j] <= -327.675f) {
                t[j] = t[j] > 0.0f ? 327.67f : -327.67f; /* saturate, never onto the SNA value */
            }
        }
        m.tau1 = dualarm_vdc_cmd_a_tau1_encode(rnd(t[0], 0.01f));
        m.tau2 = dualarm_vdc_cmd_a_tau2_encode(rnd(t[1], 0.01f));
        m.tau3 = dualarm_vdc_cmd_a_tau3_encode(rnd(t[2], 0.01f));
        m.mode = (uint8_t)mode_of(c->status);
        m.alive = (uint8_t)alive;
        m.crc = 0;
        dualarm_vdc_cmd_a_pack(d, &m, 8);
        frame_seal(id, d);
        slcan_send(&x->bus[b], id, d);
    }
    if (c->status != 0 || (c->cycle % 10) == 0) {
        struct dualarm_vdc_status_a_t m;
        uint8_t d[8];
        m.cycle = (uint32_t)(c->cycle & 0xFFFFFF);
        m.status = (int8_t)(c->status < -128 ? -128 : c->status);
        m.flags = (uint8_t)(c->flags & 0xFF);
        m.bad_index = (int16_t)(c->bad_index > 2047 ? 2047 : c->bad_index);
        m.alive = (uint8_t)alive;
        m.crc = 0;
        dualarm_vdc_status_a_pack(d, &m, 8);
        frame_seal(0x1F0u, d);
        slcan_send(&x->bus[0], 0x1F0u, d);
    }
}

static void try_cycle(can_ctx_t *x)
{
    app_state_t s;
    app_cmd_t c;
    int b, j;
    if (x->set[0].have != 0xFu || x->set[1].have != 0xFu) return;
    if (x->set[0].alive != x->set[1].alive || x->set[0].cycle != x->set[1].cycle) {
        reject(x, 0);
        reject(x, 1);
        return;
    }
    memset(&s, 0, sizeof s);
    s.cycle = (int64_t)x->set[0].cycle;
    s.utime = s.cycle * x->a->dt_us;
    s.n_dof = 3; /* the frame set of the DBC carries 3 joints per arm */
    for (b = 0; b < NBUS; ++b) {
        for (j = 0; j < 3; ++j) {
            s.m.q[b][j] = (vdc_real)x->set[b].q[j];
            s.m.qd[b][j] = (vdc_real)x->set[b].qd[j];
        }
        s.m.wrench[b][0] = (vdc_real)x->set[b].w[0];
        s.m.wrench[b][1] = (vdc_real)x->set[b].w[1];
        s.m.wrench[b][5] = (vdc_real)x->set[b].w[2];
    }
    s.m.f_contact = (vdc_real)x->set[0].contact;
    memset(&x->set, 0, sizeof x->set);
    switch (app_on_state(x->a, &s, &c)) {
    case 1:
        x->last_valid_us = app_now_us();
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
                uint8_t d[8];
                const int r = slcan_parse(s, s->line, s->len, &id, d);
                s->len = 0;
                if (r > 0) {
                    on_frame(x, b, id, d);
                    try_cycle(x);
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
    for (b = 0; b < NBUS; ++b) {
        snprintf(path, sizeof path, "%s/can%d", o->can_dir, b);
        if (slcan_open(&x.bus[b], path) != 0) return 1;
    }
    if (o->diag_log != NULL) {
        x.diag_log = lcm_eventlog_create(o->diag_log, "w");
        if (x.diag_log == NULL) {
            fprintf(stderr, "vdc_ctrl_app: cannot write %s\n", o->diag_log);
            return 1;
        }
    }
    snprintf(x.ch_diag, sizeof x.ch_diag, "%sDIAG", o->prefix);
    snprintf(x.ch_link, sizeof x.ch_link, "%sLINK", o->prefix);
    x.last_valid_us = app_now_us();
    while (!*stop) {
        struct pollfd p[NBUS];
        int64_t now;
        for (b = 0; b < NBUS; ++b) {
            p[b].fd = x.bus[b].fd;
            p[b].events = POLLIN;
            p[b].revents = 0;
        }
        if (poll(p, NBUS, o->timeout_ms) < 0 && errno != EINTR) break;
        for (b = 0; b < NBUS; ++b) {
            if (p[b].revents & POLLIN) pump(&x, b);
        }
        now = app_now_us();
        if (now - x.last_valid_us >= (int64_t)o->timeout_ms * 1000 && now - last_timeout_us >= (int64_t)o->timeout_ms * 1000 &&
            a->link.mode != APP_WAITING) {
            app_cmd_t c;
            const double elapsed = last_timeout_us > x.last_valid_us ? (double)(now - last_timeout_us) * 1e-6
                                                                     : (double)(now - x.last_valid_us) * 1e-6;
            app_on_timeout(a, elapsed, &c);
            send_cmd(&x, &c);
            write_diag(&x, c.cycle, 0);
            last_timeout_us = now;
        }
        if (o->idle_exit_s > 0.0 && (double)(now - x.last_valid_us) * 1e-6 > o->idle_exit_s) break;
    }
    for (b = 0; b < NBUS; ++b) {
        snprintf(path, sizeof path, "%s/can%d", o->can_dir, b);
        unlink(path);
        close(x.bus[b].fd);
    }
    if (x.diag_log != NULL) lcm_eventlog_destroy(x.diag_log);
    return 0;
}
