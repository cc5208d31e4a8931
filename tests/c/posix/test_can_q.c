/* The fixed-point build's CAN decode and torque encode (can_rx.c with VDC_REAL_Q, compiled as C++ as the M3
 * image and vdc_ctrl_app_q3 compile it): every raw value of a joint position, a joint velocity, a force and a
 * moment decoded to Q31.32 exactly (a shift, or raw / n rounded to nearest, ties away from zero), an SNA to the
 * NaN stand-in that the law's input check refuses; the torques encoded as the nearest 0.01 N m count (ties away
 * from zero), saturated at +-32767, the stand-in as 0. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "can_crc.h"
#include "can_rx.h"
#include "dualarm_vdc.h"

/* round_away(raw 2^32 / n), the exact rational rounded to nearest, ties away from zero */
static int64_t frac_ref(int32_t raw, int64_t n)
{
    const int64_t m = (raw < 0) ? -(int64_t)raw : (int64_t)raw;
    const uint64_t num = ((uint64_t)m << 33) + (uint64_t)n; /* 2 m 2^32 + n over 2 n */
    const int64_t q = (int64_t)(num / (2u * (uint64_t)n));
    return raw < 0 ? -q : q;
}

/* both buses' frame sets of one cycle, bus a's joint 1 and wrist signals set, the rest 0; the state they give */
static void decode(int32_t q1, int32_t qd1, int16_t fx, int16_t mz, int16_t tau1, int16_t contact, app_state_t *st)
{
    static uint32_t k = 10;
    can_rx_t r;
    app_link_t l;
    int b, i, done = 0;
    can_rx_reset(&r);
    memset(&l, 0, sizeof l);
    ++k;
    for (b = 0; b < 2; ++b) {
        const uint32_t base = b == 0 ? 0x100u : 0x200u;
        struct dualarm_vdc_tau_a_t t;
        struct dualarm_vdc_sync_a_t s;
        struct dualarm_vdc_jq_a_t q;
        struct dualarm_vdc_jqd_a_t qd;
        struct dualarm_vdc_wrist_a_t w;
        uint32_t id[5];
        uint8_t d[5][8];
        memset(&t, 0, sizeof t);
        memset(&s, 0, sizeof s);
        memset(&q, 0, sizeof q);
        memset(&qd, 0, sizeof qd);
        memset(&w, 0, sizeof w);
        s.cycle = k;
        s.applied_age = 0;
        s.alive = t.alive = q.alive = qd.alive = w.alive = (uint8_t)(k & 0xF);
        if (b == 0) {
            q.q1 = q1;
            qd.qd1 = qd1;
            w.fx = fx;
            w.mz = mz;
            t.tau1 = tau1;
            s.contact_force = contact;
        }
        id[0] = base + 0x31u;
        dualarm_vdc_tau_a_pack(d[0], &t, 8);
        id[1] = base;
        dualarm_vdc_sync_a_pack(d[1], &s, 8);
        id[2] = base + 0x20u;
        dualarm_vdc_jq_a_pack(d[2], &q, 8);
        id[3] = base + 0x21u;
        dualarm_vdc_jqd_a_pack(d[3], &qd, 8);
        id[4] = base + 0x30u;
        dualarm_vdc_wrist_a_pack(d[4], &w, 8);
        for (i = 0; i < 5; ++i) {
            d[i][7] = can_crc8(id[i], d[i]);
            done += can_rx_frame(&r, &l, b, id[i], d[i], 8, st);
        }
    }
    assert_int_equal(done, 1);
    assert_int_equal(l.rx_bad_frame, 0);
}

static void test_positions_and_velocities_are_shifts(void **unused)
{
    int32_t raw;
    app_state_t st;
    (void)unused;
    for (raw = -65535; raw <= 65535; raw += 7) {
        decode(raw, -raw, 0, 0, 0, 0, &st);
        assert_true(st.m.q[0][0].raw == (int64_t)raw * ((int64_t)1 << 18));      /* 2^-14 rad a count */
        assert_true(st.m.qd[0][0].raw == -(int64_t)raw * ((int64_t)1 << 20));    /* 2^-12 rad/s */
    }
    decode(-65536, -65536, 0, 0, 0, 0, &st); /* the SNA of a 17-bit signal */
    assert_true(st.m.q[0][0].raw == CAN_SNA_Q && st.m.qd[0][0].raw == CAN_SNA_Q);
}

static void test_forces_moments_torques_are_rounded_divisions(void **unused)
{
    int32_t raw;
    app_state_t st;
    (void)unused;
    for (raw = -32767; raw <= 32767; ++raw) {
        decode(0, 0, (int16_t)raw, (int16_t)-raw, (int16_t)raw, (int16_t)-raw, &st);
        assert_true(st.m.wrench[0][0].raw == frac_ref(raw, 50));        /* 0.02 N a count */
        assert_true(st.m.wrench[0][5].raw == frac_ref(-raw, 200));      /* 0.005 N m */
        assert_true(st.tau_applied[0][0].raw == frac_ref(raw, 100));   /* 0.01 N m */
        assert_true(st.m.f_contact.raw == frac_ref(-raw, 50));
        assert_int_equal(st.tau_known, 1);
    }
    decode(0, 0, INT16_MIN, INT16_MIN, INT16_MIN, INT16_MIN, &st); /* SNA */
    assert_true(st.m.wrench[0][0].raw == CAN_SNA_Q && st.m.wrench[0][5].raw == CAN_SNA_Q);
    assert_true(st.m.f_contact.raw == CAN_SNA_Q);
    assert_int_equal(st.tau_known, 0); /* an SNA torque is not known */
}

/* the nearest count to raw 100 2^-32, ties away from zero, saturated at +-32767 (exact integers: |raw| < 2^56) */
static int tau_ref(int64_t raw)
{
    const uint64_t m = (raw < 0) ? (0u - (uint64_t)raw) : (uint64_t)raw;
    uint64_t n;
    if (m >= ((uint64_t)1 << 56)) {
        n = 32767u;
    } else {
        n = (2u * (m * 100u) + ((uint64_t)1 << 32)) >> 33;
        n = n > 32767u ? 32767u : n;
    }
    return raw < 0 ? -(int)n : (int)n;
}

static void test_torques_encode_to_the_nearest_count(void **unused)
{
    const int64_t one = (int64_t)1 << 32;
    int64_t c;
    (void)unused;
    for (c = -32767; c <= 32767; ++c) {
        /* the count itself, a tie (half a count beyond it, away from zero stays), and values beside the tie */
        const int64_t at = frac_ref((int32_t)c, 100);
        const int64_t half = one / 200; /* 0.005 N m, rounded down */
        const int64_t vals[4] = {at, at + half - 2, at - half + 2, at + ((c >= 0) ? half + 2 : -half - 2)};
        int i;
        for (i = 0; i < 4; ++i) {
            assert_int_equal(can_tau_raw_q(vdc_qreal::from_raw(vals[i])), tau_ref(vals[i]));
        }
        assert_int_equal(can_tau_raw_q(vdc_qreal::from_raw(at)), (int)c);
    }
    /* beyond the signal: saturated, never onto the SNA value -32768 */
    assert_int_equal(can_tau_raw_q(vdc_qreal::from_raw(frac_ref(32767, 100) + one / 100)), 32767);
    assert_int_equal(can_tau_raw_q(vdc_qreal::from_raw(-1000 * one)), -32767);
    assert_int_equal(can_tau_raw_q(vdc_qreal::from_raw(-INT64_MAX)), -32767);
    assert_int_equal(can_tau_raw_q(vdc_qreal::from_raw(INT64_MAX - 1)), 32767);
    assert_int_equal(can_tau_raw_q(vdc_qreal::from_raw(CAN_SNA_Q)), 0); /* the NaN stand-in, as the float build's NaN */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_positions_and_velocities_are_shifts),
        cmocka_unit_test(test_forces_moments_torques_are_rounded_divisions),
        cmocka_unit_test(test_torques_encode_to_the_nearest_count),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
