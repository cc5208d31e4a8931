#include "can_rx.h"

#include <math.h>
#include <string.h>

#include "can_crc.h"
#include "dualarm_vdc.h"

static int alive_of(const uint8_t d[8]) { return (d[6] >> 4) & 0xF; }
/* SNA (the most negative raw value of a signed physical signal) -> NaN */
float can_sna16(int16_t raw, float value) { return raw == INT16_MIN ? NAN : value; }
float can_sna17(int32_t raw, float value) { return raw == -65536 ? NAN : value; }
/* round to nearest before the generated encoders, which truncate */
float can_round(float v, float scale) { return v + (v >= 0.0f ? 0.5f : -0.5f) * scale; }

#ifdef VDC_REAL_Q
/* raw 2^-shift as Q31.32 (q: 2^-14, qd: 2^-12), exact; the SNA (the most negative raw value) as CAN_SNA_Q */
static vdc_real q_pow2(int32_t raw, int32_t sna, int shift)
{
    return vdc_qreal::from_raw(raw == sna ? CAN_SNA_Q : (int64_t)((uint64_t)(int64_t)raw << (32 - shift)));
}
/* raw / n as Q31.32 (0.02 = 1/50, 0.005 = 1/200, 0.01 = 1/100), rounded to nearest; the SNA as CAN_SNA_Q */
static vdc_real q_frac(int32_t raw, int32_t sna, uint32_t n)
{
    return raw == sna ? vdc_qreal::from_raw(CAN_SNA_Q)
                      : vdc_qreal::from_raw(vdc_qreal_div_small_c((int64_t)((uint64_t)(int64_t)raw << 32), n));
}
#define DEC17_POW2(raw, shift) q_pow2((int32_t)(raw), -65536, (shift))
#define DEC16_FRAC(raw, n) q_frac((int32_t)(raw), INT16_MIN, (n))
#define CAN_KNOWN(v) ((v).raw != CAN_SNA_Q)

int16_t can_tau_raw_q(vdc_real tau)
{
    /* |tau| 100 2^-32 rounded half away from zero; 327.67 N m and beyond (and the NaN stand-in) saturate */
    const int64_t r = tau.raw;
    const uint64_t lim = (uint64_t)32767 << 32; /* 327.67 N m in hundredths, Q31.32 */
    uint64_t m;
    int64_t n;
    if (r == CAN_SNA_Q) return 0;
    m = (r < 0) ? (0u - (uint64_t)r) : (uint64_t)r;
    if (m >= ((uint64_t)1 << 56)) { /* 2^24 N m and beyond (m x 100 would overflow): saturated */
        n = 32767;
    } else {
        m = m * 100u;
        n = (m >= lim) ? 32767 : (int64_t)((m + ((uint64_t)1 << 31)) >> 32);
        if (n > 32767) n = 32767; /* 327.675 N m and up round onto 32768 */
    }
    return (int16_t)((r < 0) ? -n : n);
}
#else
#define CAN_KNOWN(v) isfinite(v)
#endif

void can_rx_reset(can_rx_t *r)
{
    memset(r, 0, sizeof(*r));
}

static void drop(can_rx_t *r, app_link_t *link, int b)
{
    link->rx_bad_frame++;
    memset(&r->set[b], 0, sizeof r->set[b]);
}

/* the slot of a state frame of bus b in its cycle's set (0 SYNC, 1 JQ, 2 JQD, 3 WRIST, 4 TAU), -1: not one */
static int slot_of(int b, uint32_t id)
{
    const uint32_t base = b == 0 ? 0x100u : 0x200u;
    if (b < 0 || b > 1) return -1;
    if (id == base) return 0;
    if (id == base + 0x20u) return 1;
    if (id == base + 0x21u) return 2;
    if (id == base + 0x30u) return 3;
    if (id == base + 0x31u) return 4;
    return -1;
}

/* 1 when a bus's set is complete: SYNC, JQ, JQD and WRIST. TAU is not needed: a plant sends it first in the set,
 * when SYNC's AppliedAge is not 0 and in a resend, so it is in by then or the set goes without it (lost, or a
 * plant that does not send it) */
static int complete(const can_bus_set_t *s)
{
    return (s->have & 0xFu) == 0xFu;
}

int can_rx_repeat(const can_rx_t *r, int b, uint32_t id, const uint8_t *d, int dlc)
{
    const int slot = slot_of(b, id);
    int alive;
    if (slot < 0 || dlc != 8) return 0;
    alive = alive_of(d);
    if (r->done != 0u && alive == r->done_alive) return 1; /* of the set completed last */
    if (r->set[b].have == 0u || alive != r->set[b].alive) return 0;
    /* a second copy in this set; or a TAU frame after other frames of its set: a plant sends TAU first, so one
     * that comes later opens a re-sent copy of the set */
    return (r->set[b].have & (1u << slot)) != 0u || slot == 4;
}

int can_rx_frame(can_rx_t *r, app_link_t *link, int b, uint32_t id, const uint8_t *d, int dlc, app_state_t *st)
{
    can_bus_set_t *s;
    const int slot = slot_of(b, id);
    int j;
    if (slot < 0) return 0; /* not for the controller */
    s = &r->set[b];
    if (dlc != 8 || can_crc8(id, d) != d[7]) {
        drop(r, link, b);
        return 0;
    }
    if (s->have != 0u && alive_of(d) != s->alive) {
        /* a frame of another cycle: this bus's set goes, and this frame starts a new one. A set that was
         * complete (waiting for its partner on the other bus) gave way to a newer cycle: superseded, as a
         * state the link passed over; an incomplete one lost a frame on the bus. */
        if (complete(s)) {
            link->rx_superseded++;
            memset(s, 0, sizeof(*s));
        } else {
            drop(r, link, b);
        }
    }
    s->alive = alive_of(d);
    if (slot == 0) {
        struct dualarm_vdc_sync_a_t m;
        dualarm_vdc_sync_a_unpack(&m, d, 8); /* SYNC_A and SYNC_B share the layout */
        s->cycle = m.cycle;
#ifdef VDC_REAL_Q
        s->contact = DEC16_FRAC(m.contact_force, 50u);
#else
        s->contact = can_sna16(m.contact_force, dualarm_vdc_sync_a_contact_force_decode(m.contact_force));
#endif
        s->applied_age = (int)m.applied_age;
    } else if (slot == 1) {
        struct dualarm_vdc_jq_a_t m;
        dualarm_vdc_jq_a_unpack(&m, d, 8);
#ifdef VDC_REAL_Q
        s->q[0] = DEC17_POW2(m.q1, 14);
        s->q[1] = DEC17_POW2(m.q2, 14);
        s->q[2] = DEC17_POW2(m.q3, 14);
#else
        s->q[0] = can_sna17(m.q1, dualarm_vdc_jq_a_q1_decode(m.q1));
        s->q[1] = can_sna17(m.q2, dualarm_vdc_jq_a_q2_decode(m.q2));
        s->q[2] = can_sna17(m.q3, dualarm_vdc_jq_a_q3_decode(m.q3));
#endif
    } else if (slot == 2) {
        struct dualarm_vdc_jqd_a_t m;
        dualarm_vdc_jqd_a_unpack(&m, d, 8);
#ifdef VDC_REAL_Q
        s->qd[0] = DEC17_POW2(m.qd1, 12);
        s->qd[1] = DEC17_POW2(m.qd2, 12);
        s->qd[2] = DEC17_POW2(m.qd3, 12);
#else
        s->qd[0] = can_sna17(m.qd1, dualarm_vdc_jqd_a_qd1_decode(m.qd1));
        s->qd[1] = can_sna17(m.qd2, dualarm_vdc_jqd_a_qd2_decode(m.qd2));
        s->qd[2] = can_sna17(m.qd3, dualarm_vdc_jqd_a_qd3_decode(m.qd3));
#endif
    } else if (slot == 3) {
        struct dualarm_vdc_wrist_a_t m;
        dualarm_vdc_wrist_a_unpack(&m, d, 8);
#ifdef VDC_REAL_Q
        s->w[0] = DEC16_FRAC(m.fx, 50u);
        s->w[1] = DEC16_FRAC(m.fy, 50u);
        s->w[2] = DEC16_FRAC(m.mz, 200u);
#else
        s->w[0] = can_sna16(m.fx, dualarm_vdc_wrist_a_fx_decode(m.fx));
        s->w[1] = can_sna16(m.fy, dualarm_vdc_wrist_a_fy_decode(m.fy));
        s->w[2] = can_sna16(m.mz, dualarm_vdc_wrist_a_mz_decode(m.mz));
#endif
    } else {
        struct dualarm_vdc_tau_a_t m;
        dualarm_vdc_tau_a_unpack(&m, d, 8); /* TAU_A and TAU_B share the layout */
#ifdef VDC_REAL_Q
        s->tau[0] = DEC16_FRAC(m.tau1, 100u);
        s->tau[1] = DEC16_FRAC(m.tau2, 100u);
        s->tau[2] = DEC16_FRAC(m.tau3, 100u);
#else
        s->tau[0] = can_sna16(m.tau1, dualarm_vdc_tau_a_tau1_decode(m.tau1));
        s->tau[1] = can_sna16(m.tau2, dualarm_vdc_tau_a_tau2_decode(m.tau2));
        s->tau[2] = can_sna16(m.tau3, dualarm_vdc_tau_a_tau3_decode(m.tau3));
#endif
    }
    s->have |= 1u << slot;
    if (!complete(&r->set[0]) || !complete(&r->set[1])) return 0;
    if (r->set[0].alive != r->set[1].alive || r->set[0].cycle != r->set[1].cycle) {
        /* The buses are out of step (a burst after a late cycle, a frame lost on one bus): the older set
         * goes and the newer one waits for its partner. Dropping both would keep them out of step for
         * good: the bus read first would always complete a cycle ahead of the other. */
        const int older = (int32_t)(r->set[0].cycle - r->set[1].cycle) < 0 ? 0 : 1;
        link->rx_superseded++; /* a complete set whose partner was passed over on the other bus */
        memset(&r->set[older], 0, sizeof r->set[older]);
        return 0;
    }
    memset(st, 0, sizeof(*st));
    st->cycle = (int64_t)r->set[0].cycle;
    st->n_dof = 3; /* the frame set of the DBC carries 3 joints per arm */
    for (b = 0; b < 2; ++b) {
        for (j = 0; j < 3; ++j) {
            st->m.q[b][j] = (vdc_real)r->set[b].q[j];
            st->m.qd[b][j] = (vdc_real)r->set[b].qd[j];
        }
        st->m.wrench[b][0] = (vdc_real)r->set[b].w[0];
        st->m.wrench[b][1] = (vdc_real)r->set[b].w[1];
        st->m.wrench[b][5] = (vdc_real)r->set[b].w[2];
    }
    /* the torques the plant applies, when it sent them: both buses' TAU frames, and finite (an SNA is not known) */
    st->tau_known = ((r->set[0].have & r->set[1].have & 0x10u) != 0u) ? 1 : 0;
    for (b = 0; b < 2 && st->tau_known != 0; ++b) {
        for (j = 0; j < 3; ++j) {
            if (!CAN_KNOWN(r->set[b].tau[j])) {
                st->tau_known = 0;
            }
            st->tau_applied[b][j] = (vdc_real)r->set[b].tau[j];
        }
    }
    st->m.f_contact = (vdc_real)r->set[0].contact;
    /* AppliedAge: the command of cycle - 1 - age was applied; 15: one of cycle - 16 or older (APP_APPLIED_OLDER), or none */
    if ((int64_t)r->set[0].cycle < 1 + r->set[0].applied_age) {
        st->applied_cycle = -1;
    } else if (r->set[0].applied_age >= 15) {
        st->applied_cycle = APP_APPLIED_OLDER;
    } else {
        st->applied_cycle = (int64_t)r->set[0].cycle - 1 - r->set[0].applied_age;
    }
    r->done = 1u;
    r->done_alive = r->set[0].alive;
    memset(r->set, 0, sizeof r->set);
    return 1;
}

int can_cmd_mode(int32_t status)
{
    if (status == 0) return 0;
    if (status == APP_ERR_TIMEOUT) return 1;
    if (status == (int32_t)VDC_ERR_INPUT_NONFINITE || status == (int32_t)VDC_ERR_INPUT_RANGE) return 2;
    return 3;
}

void can_status_fields(const app_cmd_t *c, uint16_t *cycle, int8_t *status, uint16_t *flags, int16_t *bad_index)
{
    *cycle = (uint16_t)(c->cycle & 0xFFFF);
    *status = (int8_t)(c->status < -128 ? -128 : (c->status > 127 ? 127 : c->status));
    *flags = (uint16_t)(c->flags & 0xFFFF);
    *bad_index = (int16_t)(c->bad_index > 2047 ? 2047 : (c->bad_index < -2048 ? -2048 : c->bad_index));
}

float can_tau_ready(vdc_real tau)
{
    /* range check before encoding: the torque limit (300 N m) lies inside the DBC's +-327 N m (the classic and the
     * FD commands' torque signals share the range and the 0.01 N m quantum) */
    float t = (float)tau;
    if (t != t) {
        t = 0.0f;
    } else if (!dualarm_vdc_cmd_a_tau1_is_in_phys_range(t) || t <= -327.675f) {
        t = t > 0.0f ? 327.67f : -327.67f; /* saturate, never onto the SNA value */
    }
    return can_round(t, 0.01f);
}

int can_tx_command(const app_cmd_t *c, uint32_t id[3], int bus[3], uint8_t data[3][8])
{
    int b, n = 0;
    const int alive = (int)(c->cycle & 0xF);
    for (b = 0; b < 2; ++b) {
        struct dualarm_vdc_cmd_a_t m;
        id[n] = b == 0 ? 0x110u : 0x210u;
        bus[n] = b;
#ifdef VDC_REAL_Q
        m.tau1 = can_tau_raw_q(c->tau[b][0]);
        m.tau2 = can_tau_raw_q(c->tau[b][1]);
        m.tau3 = can_tau_raw_q(c->tau[b][2]);
#else
        m.tau1 = dualarm_vdc_cmd_a_tau1_encode(can_tau_ready(c->tau[b][0]));
        m.tau2 = dualarm_vdc_cmd_a_tau2_encode(can_tau_ready(c->tau[b][1]));
        m.tau3 = dualarm_vdc_cmd_a_tau3_encode(can_tau_ready(c->tau[b][2]));
#endif
        m.mode = (uint8_t)can_cmd_mode(c->status);
        m.alive = (uint8_t)alive;
        m.crc = 0;
        dualarm_vdc_cmd_a_pack(data[n], &m, 8);
        data[n][7] = can_crc8(id[n], data[n]);
        ++n;
    }
    if (c->status != 0 || (c->cycle % 10) == 0) {
        struct dualarm_vdc_status_a_t m;
        id[n] = 0x1F0u;
        bus[n] = 0;
        can_status_fields(c, &m.cycle, &m.status, &m.flags, &m.bad_index);
        m.alive = (uint8_t)alive;
        m.crc = 0;
        dualarm_vdc_status_a_pack(data[n], &m, 8);
        data[n][7] = can_crc8(id[n], data[n]);
        ++n;
    }
    return n;
}

int slcan_format_frame(char buf[32], uint32_t id, const uint8_t d[8])
{
    static const char hex[] = "0123456789ABCDEF";
    int i, n = 0;
    buf[n++] = 't';
    buf[n++] = hex[(id >> 8) & 0xFu];
    buf[n++] = hex[(id >> 4) & 0xFu];
    buf[n++] = hex[id & 0xFu];
    buf[n++] = '8';
    for (i = 0; i < 8; ++i) {
        buf[n++] = hex[d[i] >> 4];
        buf[n++] = hex[d[i] & 0xFu];
    }
    buf[n++] = '\r';
    return n;
}

int slcan_hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

int slcan_parse_line(const char *l, int n, uint32_t *id, int *dlc, uint8_t d[8])
{
    int i;
    if (n <= 0) return 0;
    if (l[0] != 't') return 0; /* a command (S8, O, C, V, ...) */
    if (n < 5) return -1;
    *id = 0;
    for (i = 1; i <= 3; ++i) {
        const int v = slcan_hexval(l[i]);
        if (v < 0) return -1;
        *id = (*id << 4) | (uint32_t)v;
    }
    *dlc = slcan_hexval(l[4]);
    if (*dlc < 0 || *dlc > 8 || n != 5 + 2 * *dlc) return -1;
    memset(d, 0, 8);
    for (i = 0; i < *dlc; ++i) {
        const int hi = slcan_hexval(l[5 + 2 * i]), lo = slcan_hexval(l[6 + 2 * i]);
        if (hi < 0 || lo < 0) return -1;
        d[i] = (uint8_t)(hi * 16 + lo);
    }
    return 1;
}
