#include "can_fd.h"

#include <math.h>
#include <string.h>

#include "can_crc.h"
#include "can_rx.h"
#include "dualarm_vdc_fd.h"

/* The CAN FD frames carry 7 joints per arm: a build of a smaller preset (planar3) has no CAN FD link; its
 * controller process refuses --transport canfd (main.c), and the frame functions below refuse every frame. */

#define ID_STATE_A 0x140u
#define ID_STATE_B 0x240u
#define ID_CMD_A 0x150u
#define ID_CMD_B 0x250u
#define ID_STATUS 0x1F0u

static const int DLC_LEN[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};

int can_fd_dlc_len(int code)
{
    return (code >= 0 && code < 16) ? DLC_LEN[code] : -1;
}

int can_fd_len_dlc(int len)
{
    int c;
    for (c = 0; c < 16; ++c) {
        if (DLC_LEN[c] == len) return c;
    }
    return -1;
}

/* the alive counter: bits 496-499 of a state frame (byte 62, low nibble) */
static int alive_of(const uint8_t *d) { return d[62] & 0xF; }
void can_fd_rx_reset(can_fd_rx_t *r)
{
    memset(r, 0, sizeof(*r));
}

static int arm_of(uint32_t id)
{
    return id == ID_STATE_A ? 0 : (id == ID_STATE_B ? 1 : -1);
}

static void drop(can_fd_rx_t *r, app_link_t *link)
{
    link->rx_bad_frame++;
    r->have = 0u;
}

int can_fd_rx_repeat(const can_fd_rx_t *r, uint32_t id, const uint8_t *d, int len)
{
    const int b = arm_of(id);
    int alive;
    if (b < 0 || len != 64) return 0;
    alive = alive_of(d);
    if (r->done != 0u && alive == r->done_alive) return 1;
    return (r->have & (1u << b)) != 0u && alive == r->alive;
}

#if VDC_MAX_DOF >= CAN_FD_JOINTS
/* arm b's 64-byte state frame (STATE_FD_A and STATE_FD_B share the layout) into the set */
static void unpack_state(can_fd_rx_t *r, int b, const uint8_t *d)
{
    struct dualarm_vdc_fd_state_fd_a_t m;
    dualarm_vdc_fd_state_fd_a_unpack(&m, d, 64);
    r->q[b][0] = can_sna17(m.q1, dualarm_vdc_fd_state_fd_a_q1_decode(m.q1));
    r->q[b][1] = can_sna17(m.q2, dualarm_vdc_fd_state_fd_a_q2_decode(m.q2));
    r->q[b][2] = can_sna17(m.q3, dualarm_vdc_fd_state_fd_a_q3_decode(m.q3));
    r->q[b][3] = can_sna17(m.q4, dualarm_vdc_fd_state_fd_a_q4_decode(m.q4));
    r->q[b][4] = can_sna17(m.q5, dualarm_vdc_fd_state_fd_a_q5_decode(m.q5));
    r->q[b][5] = can_sna17(m.q6, dualarm_vdc_fd_state_fd_a_q6_decode(m.q6));
    r->q[b][6] = can_sna17(m.q7, dualarm_vdc_fd_state_fd_a_q7_decode(m.q7));
    r->qd[b][0] = can_sna17(m.qd1, dualarm_vdc_fd_state_fd_a_qd1_decode(m.qd1));
    r->qd[b][1] = can_sna17(m.qd2, dualarm_vdc_fd_state_fd_a_qd2_decode(m.qd2));
    r->qd[b][2] = can_sna17(m.qd3, dualarm_vdc_fd_state_fd_a_qd3_decode(m.qd3));
    r->qd[b][3] = can_sna17(m.qd4, dualarm_vdc_fd_state_fd_a_qd4_decode(m.qd4));
    r->qd[b][4] = can_sna17(m.qd5, dualarm_vdc_fd_state_fd_a_qd5_decode(m.qd5));
    r->qd[b][5] = can_sna17(m.qd6, dualarm_vdc_fd_state_fd_a_qd6_decode(m.qd6));
    r->qd[b][6] = can_sna17(m.qd7, dualarm_vdc_fd_state_fd_a_qd7_decode(m.qd7));
    r->w[b][0] = can_sna16(m.fx, dualarm_vdc_fd_state_fd_a_fx_decode(m.fx));
    r->w[b][1] = can_sna16(m.fy, dualarm_vdc_fd_state_fd_a_fy_decode(m.fy));
    r->w[b][2] = can_sna16(m.fz, dualarm_vdc_fd_state_fd_a_fz_decode(m.fz));
    r->w[b][3] = can_sna16(m.mx, dualarm_vdc_fd_state_fd_a_mx_decode(m.mx));
    r->w[b][4] = can_sna16(m.my, dualarm_vdc_fd_state_fd_a_my_decode(m.my));
    r->w[b][5] = can_sna16(m.mz, dualarm_vdc_fd_state_fd_a_mz_decode(m.mz));
    r->cycle[b] = m.cycle;
    if (b == 0) {
        r->contact = can_sna16(m.contact_force, dualarm_vdc_fd_state_fd_a_contact_force_decode(m.contact_force));
    }
}

int can_fd_rx_frame(can_fd_rx_t *r, app_link_t *link, uint32_t id, const uint8_t *d, int len, app_state_t *st)
{
    const int b = arm_of(id);
    int k, j;
    if (b < 0) return 0; /* not for the controller */
    if (len != 64 || can_crc8_len(id, d, 64) != d[63]) {
        drop(r, link);
        return 0;
    }
    if (r->have != 0u && (alive_of(d) != r->alive || (r->have & (1u << b)) != 0u)) {
        if (r->done != 0u && r->alive == r->done_alive) {
            r->have = 0u; /* a resent copy of the set completed last (already answered): not a fault */
        } else {
            drop(r, link); /* a frame of another cycle, or a second copy: the incomplete set goes, this one starts anew */
        }
    }
    r->alive = alive_of(d);
    unpack_state(r, b, d);
    r->have |= 1u << b;
    if (r->have != 0x3u) return 0;
    if (r->cycle[0] != r->cycle[1]) {
        /* the same alive counter, but the two frames name different cycles: the set is broken, this frame
         * starts the next one */
        drop(r, link);
        r->have = 1u << b;
        return 0;
    }
    memset(st, 0, sizeof(*st));
    st->cycle = (int64_t)r->cycle[0];
    st->applied_cycle = -1; /* the FD frame set does not carry it */
    st->n_dof = CAN_FD_JOINTS;
    for (k = 0; k < 2; ++k) {
        for (j = 0; j < CAN_FD_JOINTS; ++j) {
            st->m.q[k][j] = (vdc_real)r->q[k][j];
            st->m.qd[k][j] = (vdc_real)r->qd[k][j];
        }
        for (j = 0; j < 6; ++j) {
            st->m.wrench[k][j] = (vdc_real)r->w[k][j];
        }
    }
    st->m.f_contact = (vdc_real)r->contact;
    r->done = 1u;
    r->done_alive = r->alive;
    r->have = 0u;
    return 1;
}

int can_fd_tx_command(const app_cmd_t *c, uint32_t id[3], int len[3], uint8_t data[3][CAN_FD_MAX_LEN])
{
    int b, n = 0;
    const int alive = (int)(c->cycle & 0xF);
    for (b = 0; b < 2; ++b) {
        struct dualarm_vdc_fd_cmd_fd_a_t m; /* CMD_FD_A and CMD_FD_B share the layout */
        int16_t raw[CAN_FD_JOINTS];
        int j;
        for (j = 0; j < CAN_FD_JOINTS; ++j) {
            raw[j] = dualarm_vdc_fd_cmd_fd_a_tau1_encode(can_tau_ready(c->tau[b][j]));
        }
        id[n] = b == 0 ? ID_CMD_A : ID_CMD_B;
        len[n] = 16;
        m.tau1 = raw[0];
        m.tau2 = raw[1];
        m.tau3 = raw[2];
        m.tau4 = raw[3];
        m.tau5 = raw[4];
        m.tau6 = raw[5];
        m.tau7 = raw[6];
        m.mode = (uint8_t)can_cmd_mode(c->status);
        m.alive = (uint8_t)alive;
        m.crc = 0;
        memset(data[n], 0, CAN_FD_MAX_LEN);
        dualarm_vdc_fd_cmd_fd_a_pack(data[n], &m, 16);
        data[n][15] = can_crc8_len(id[n], data[n], 16);
        ++n;
    }
    if (c->status != 0 || (c->cycle % 10) == 0) {
        struct dualarm_vdc_fd_status_fd_t m;
        id[n] = ID_STATUS;
        len[n] = 8;
        can_status_fields(c, &m.cycle, &m.status, &m.flags, &m.bad_index);
        m.alive = (uint8_t)alive;
        m.crc = 0;
        memset(data[n], 0, CAN_FD_MAX_LEN);
        dualarm_vdc_fd_status_fd_pack(data[n], &m, 8);
        data[n][7] = can_crc8_len(id[n], data[n], 8);
        ++n;
    }
    return n;
}

#else
int can_fd_rx_frame(can_fd_rx_t *r, app_link_t *link, uint32_t id, const uint8_t *d, int len, app_state_t *st)
{
    (void)id, (void)d, (void)len, (void)st;
    drop(r, link);
    return -1;
}

int can_fd_tx_command(const app_cmd_t *c, uint32_t id[3], int len[3], uint8_t data[3][CAN_FD_MAX_LEN])
{
    (void)c, (void)id, (void)len, (void)data;
    return 0;
}
#endif

int slcan_format_fd_frame(char *buf, uint32_t id, const uint8_t *d, int len)
{
    static const char hex[] = "0123456789ABCDEF";
    const int code = can_fd_len_dlc(len);
    int i, n = 0;
    if (code < 0) return -1;
    buf[n++] = 'b';
    buf[n++] = hex[(id >> 8) & 0xFu];
    buf[n++] = hex[(id >> 4) & 0xFu];
    buf[n++] = hex[id & 0xFu];
    buf[n++] = hex[code];
    for (i = 0; i < len; ++i) {
        buf[n++] = hex[d[i] >> 4];
        buf[n++] = hex[d[i] & 0xFu];
    }
    buf[n++] = '\r';
    return n;
}

int slcan_parse_fd_line(const char *l, int n, uint32_t *id, int *len, uint8_t d[CAN_FD_MAX_LEN])
{
    int i, code;
    if (n <= 0) return 0;
    if (l[0] != 't' && l[0] != 'd' && l[0] != 'b') return 0; /* a command (S8, Y5, O, C, V, ...) */
    if (n < 5) return -1;
    *id = 0;
    for (i = 1; i <= 3; ++i) {
        const int v = slcan_hexval(l[i]);
        if (v < 0) return -1;
        *id = (*id << 4) | (uint32_t)v;
    }
    code = slcan_hexval(l[4]);
    *len = (l[0] == 't') ? (code <= 8 ? code : -1) : can_fd_dlc_len(code);
    if (code < 0 || *len < 0 || n != 5 + 2 * *len) return -1;
    memset(d, 0, CAN_FD_MAX_LEN);
    for (i = 0; i < *len; ++i) {
        const int hi = slcan_hexval(l[5 + 2 * i]), lo = slcan_hexval(l[6 + 2 * i]);
        if (hi < 0 || lo < 0) return -1;
        d[i] = (uint8_t)(hi * 16 + lo);
    }
    return 1;
}
