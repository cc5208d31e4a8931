/* The controller's CAN frame set assembly (can_rx.c): complete sets, and the
 * buses falling out of step after a burst (a late cycle, then two cycles at once), a retrying host's
 * copies told apart from the next cycle's frames. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>
#include <math.h>

#include "can_crc.h"
#include "can_rx.h"
#include "dualarm_vdc.h"

typedef struct {
    uint32_t id;
    uint8_t d[8];
} fr_t;

/* the 4 frames of one bus for cycle k (zero readings) */
static void bus_frames(int b, uint32_t k, fr_t f[4])
{
    const uint32_t base = b == 0 ? 0x100u : 0x200u;
    struct dualarm_vdc_sync_a_t s = {0};
    struct dualarm_vdc_jq_a_t q = {0};
    struct dualarm_vdc_jqd_a_t qd = {0};
    struct dualarm_vdc_wrist_a_t w = {0};
    int i;
    s.cycle = k;
    s.alive = q.alive = qd.alive = w.alive = (uint8_t)(k & 0xF);
    f[0].id = base;
    dualarm_vdc_sync_a_pack(f[0].d, &s, 8);
    f[1].id = base + 0x20u;
    dualarm_vdc_jq_a_pack(f[1].d, &q, 8);
    f[2].id = base + 0x21u;
    dualarm_vdc_jqd_a_pack(f[2].d, &qd, 8);
    f[3].id = base + 0x30u;
    dualarm_vdc_wrist_a_pack(f[3].d, &w, 8);
    for (i = 0; i < 4; ++i) f[i].d[7] = can_crc8(f[i].id, f[i].d);
}

/* feed bus b's frames of cycle k; returns how many completed a set (and the last cycle completed) */
static int feed(can_rx_t *r, app_link_t *l, int b, uint32_t k, int64_t *done)
{
    fr_t f[4];
    app_state_t s;
    int i, n = 0;
    bus_frames(b, k, f);
    for (i = 0; i < 4; ++i) {
        if (can_rx_frame(r, l, b, f[i].id, f[i].d, 8, &s)) {
            ++n;
            *done = s.cycle;
        }
    }
    return n;
}

static void test_a_set_completes(void **st)
{
    can_rx_t r;
    app_link_t l;
    int64_t done = -1;
    (void)st;
    can_rx_reset(&r);
    memset(&l, 0, sizeof l);
    assert_int_equal(feed(&r, &l, 0, 5, &done), 0);
    assert_int_equal(feed(&r, &l, 1, 5, &done), 1);
    assert_int_equal(done, 5);
    assert_int_equal(l.rx_bad_frame, 0);
}

static void test_buses_out_of_step_recover(void **st)
{
    /* The controller reads bus a before bus b. After a late cycle the host sends cycles 186 and 187 at
     * once: bus a completes 186, then 187; bus b then completes 186 against a's 187. From 188 on every
     * cycle must complete again (before the fix, both sets were dropped every cycle from then on). */
    can_rx_t r;
    app_link_t l;
    int64_t done = -1;
    uint32_t k;
    (void)st;
    can_rx_reset(&r);
    memset(&l, 0, sizeof l);
    assert_int_equal(feed(&r, &l, 0, 186, &done), 0);
    assert_int_equal(feed(&r, &l, 0, 187, &done), 0);   /* 186 of bus a gives way to 187 */
    assert_int_equal(feed(&r, &l, 1, 186, &done), 0);   /* out of step: the older set (b's 186) goes */
    assert_int_equal(feed(&r, &l, 1, 187, &done), 1);   /* 187 completes */
    assert_int_equal(done, 187);
    for (k = 188; k < 200; ++k) {
        assert_int_equal(feed(&r, &l, 0, k, &done) + feed(&r, &l, 1, k, &done), 1);
        assert_int_equal(done, (int64_t)k);
    }
    /* no frame was lost: the two complete sets that gave way (a's 186, then b's 186) were passed over */
    assert_int_equal(l.rx_bad_frame, 0);
    assert_int_equal(l.rx_superseded, 2);
}

/* bus a's and b's frames of cycle k with the SYNCs' AppliedAge = age; the state they complete */
static int with_age(can_rx_t *r, app_link_t *l, uint32_t k, uint8_t age, app_state_t *out)
{
    int b, i, n = 0;
    for (b = 0; b < 2; ++b) {
        fr_t f[4];
        struct dualarm_vdc_sync_a_t s;
        bus_frames(b, k, f);
        dualarm_vdc_sync_a_unpack(&s, f[0].d, 8);
        s.applied_age = age;
        dualarm_vdc_sync_a_pack(f[0].d, &s, 8);
        f[0].d[7] = can_crc8(f[0].id, f[0].d);
        for (i = 0; i < 4; ++i) n += can_rx_frame(r, l, b, f[i].id, f[i].d, 8, out);
    }
    return n;
}

static void test_the_applied_age_gives_the_applied_cycle(void **st)
{
    /* AppliedAge 0: the command of k - 1 was applied; n: that of k - 1 - n; 15: k - 16 or older (or none) */
    can_rx_t r;
    app_link_t l;
    app_state_t s;
    (void)st;
    can_rx_reset(&r);
    memset(&l, 0, sizeof l);
    assert_int_equal(with_age(&r, &l, 100, 0, &s), 1);
    assert_int_equal(s.applied_cycle, 99);
    assert_int_equal(with_age(&r, &l, 101, 7, &s), 1);
    assert_int_equal(s.applied_cycle, 93);
    assert_int_equal(with_age(&r, &l, 102, 15, &s), 1);
    assert_int_equal(s.applied_cycle, APP_APPLIED_OLDER);
    assert_int_equal(with_age(&r, &l, 3, 5, &s), 1); /* older than the run: not known */
    assert_int_equal(s.applied_cycle, -1);
}

#define assert_near(a, b, tol) assert_true(fabs((double)(a) - (double)(b)) <= (double)(tol))

/* bus b's TAU frame of cycle k with the torques t1, t2, t3 [N m] */
static void tau_frame(int b, uint32_t k, double t1, double t2, double t3, fr_t *f)
{
    struct dualarm_vdc_tau_a_t t = {0};
    t.tau1 = (int16_t)(t1 / 0.01);
    t.tau2 = (int16_t)(t2 / 0.01);
    t.tau3 = (int16_t)(t3 / 0.01);
    t.alive = (uint8_t)(k & 0xF);
    f->id = (b == 0 ? 0x100u : 0x200u) + 0x31u;
    dualarm_vdc_tau_a_pack(f->d, &t, 8);
    f->d[7] = can_crc8(f->id, f->d);
}

/* cycle k with AppliedAge 15, TAU first on the buses in `with` (bit b); the state it completes */
static int with_tau(can_rx_t *r, app_link_t *l, uint32_t k, unsigned with, app_state_t *out)
{
    int b, i, n = 0;
    for (b = 0; b < 2; ++b) {
        fr_t f[4], t;
        struct dualarm_vdc_sync_a_t s;
        if ((with >> b) & 1u) {
            tau_frame(b, k, 10.0 * (b + 1), -20.5, 0.25, &t);
            n += can_rx_frame(r, l, b, t.id, t.d, 8, out);
        }
        bus_frames(b, k, f);
        dualarm_vdc_sync_a_unpack(&s, f[0].d, 8);
        s.applied_age = 15;
        dualarm_vdc_sync_a_pack(f[0].d, &s, 8);
        f[0].d[7] = can_crc8(f[0].id, f[0].d);
        for (i = 0; i < 4; ++i) n += can_rx_frame(r, l, b, f[i].id, f[i].d, 8, out);
    }
    return n;
}

static void test_tau_frames_give_the_applied_torque(void **st)
{
    /* TAU_A and TAU_B ahead of the set: the torques the plant holds are known; a set completes without them
     * (not known), and with one bus's only it is not known either */
    can_rx_t r;
    app_link_t l;
    app_state_t s;
    (void)st;
    can_rx_reset(&r);
    memset(&l, 0, sizeof l);
    assert_int_equal(with_tau(&r, &l, 200, 3u, &s), 1);
    assert_int_equal(s.tau_known, 1);
    assert_int_equal(s.applied_cycle, APP_APPLIED_OLDER);
    assert_near(s.tau_applied[0][0], 10.0, 1e-6);
    assert_near(s.tau_applied[1][0], 20.0, 1e-6);
    assert_near(s.tau_applied[0][1], -20.5, 1e-6);
    assert_near(s.tau_applied[1][2], 0.25, 1e-6);
    assert_int_equal(with_tau(&r, &l, 201, 0u, &s), 1);
    assert_int_equal(s.tau_known, 0);
    assert_int_equal(with_tau(&r, &l, 202, 1u, &s), 1);
    assert_int_equal(s.tau_known, 0);
    assert_int_equal(l.rx_bad_frame, 0);
}

static void test_a_lost_frame_is_a_bad_frame(void **st)
{
    /* bus a's set of cycle 50 loses its WRIST frame: when 51 begins, the incomplete set goes as a bad frame */
    can_rx_t r;
    app_link_t l;
    app_state_t s;
    int64_t done = -1;
    fr_t f[4];
    int i;
    (void)st;
    can_rx_reset(&r);
    memset(&l, 0, sizeof l);
    bus_frames(0, 50, f);
    for (i = 0; i < 3; ++i) assert_int_equal(can_rx_frame(&r, &l, 0, f[i].id, f[i].d, 8, &s), 0);
    assert_int_equal(feed(&r, &l, 0, 51, &done) + feed(&r, &l, 1, 51, &done), 1);
    assert_int_equal(done, 51);
    assert_int_equal(l.rx_bad_frame, 1);
    assert_int_equal(l.rx_superseded, 0);
}

/* count the frames of bus b's set of cycle k that can_rx_repeat calls repeats, feeding each after asking */
static int repeats(can_rx_t *r, app_link_t *l, int b, uint32_t k, int64_t *done, int *completed)
{
    fr_t f[4];
    app_state_t s;
    int i, n = 0;
    bus_frames(b, k, f);
    for (i = 0; i < 4; ++i) {
        n += can_rx_repeat(r, b, f[i].id, f[i].d, 8);
        if (can_rx_frame(r, l, b, f[i].id, f[i].d, 8, &s)) {
            ++*completed;
            *done = s.cycle;
        }
    }
    return n;
}

static void test_a_retrying_hosts_copies_are_told_apart(void **st)
{
    /* The lockstep host re-sends cycle k's state while it waits for the answer (the PIL link then counts
     * the work on the copies apart, main_pil.c). Copies of the set completed last and second copies within
     * the incomplete set are repeats; the frames of the next cycle never are; non-state frames never are. */
    can_rx_t r;
    app_link_t l;
    int64_t done = -1;
    int completed = 0;
    fr_t f[4];
    (void)st;
    can_rx_reset(&r);
    memset(&l, 0, sizeof l);
    assert_int_equal(repeats(&r, &l, 0, 40, &done, &completed), 0);  /* nothing completed yet */
    assert_int_equal(repeats(&r, &l, 0, 40, &done, &completed), 4);  /* bus a's 40 again, before b's */
    assert_int_equal(repeats(&r, &l, 1, 40, &done, &completed), 0);
    assert_int_equal(completed, 1);
    assert_int_equal(done, 40);
    assert_int_equal(repeats(&r, &l, 0, 40, &done, &completed), 4);  /* the retry of the answered 40 */
    assert_int_equal(repeats(&r, &l, 1, 40, &done, &completed), 4);
    assert_int_equal(completed, 2);                                   /* the retry completes again */
    assert_int_equal(repeats(&r, &l, 1, 41, &done, &completed), 0);  /* the next cycle's frames: own work */
    assert_int_equal(repeats(&r, &l, 0, 41, &done, &completed), 0);
    assert_int_equal(completed, 3);
    assert_int_equal(done, 41);
    bus_frames(0, 41, f);
    assert_int_equal(can_rx_repeat(&r, 0, 0x7FFu, f[0].d, 8), 0);     /* not a state frame */
    assert_int_equal(can_rx_repeat(&r, 0, f[0].id, f[0].d, 7), 0);    /* not 8 bytes */
    assert_int_equal(can_rx_repeat(&r, 1, f[0].id, f[0].d, 8), 0);    /* bus a's identifier on bus b */
    assert_int_equal(can_rx_repeat(&r, 0, f[0].id, f[0].d, 8), 1);
    can_rx_reset(&r);
    assert_int_equal(can_rx_repeat(&r, 0, f[0].id, f[0].d, 8), 0);    /* the reset forgets the last set */
}

static void test_a_tau_frame_after_its_set_began_is_a_repeat(void **st)
{
    /* A plant sends TAU first in a set. The host re-sends cycle k with TAU while k's set is still coming in:
     * that TAU, after other frames of the same cycle, opens the copy and is a repeat; a TAU first in the next
     * cycle's set is not. */
    can_rx_t r;
    app_link_t l;
    app_state_t s;
    fr_t f[4], t;
    (void)st;
    can_rx_reset(&r);
    memset(&l, 0, sizeof l);
    bus_frames(0, 60, f);
    tau_frame(0, 60, 1.0, 2.0, 3.0, &t);
    assert_int_equal(can_rx_repeat(&r, 0, t.id, t.d, 8), 0);   /* no set begun */
    assert_int_equal(can_rx_frame(&r, &l, 0, f[0].id, f[0].d, 8, &s), 0);
    assert_int_equal(can_rx_frame(&r, &l, 0, f[1].id, f[1].d, 8, &s), 0);
    assert_int_equal(can_rx_repeat(&r, 0, t.id, t.d, 8), 1);   /* the re-sent copy's TAU */
    tau_frame(0, 61, 1.0, 2.0, 3.0, &t);
    assert_int_equal(can_rx_repeat(&r, 0, t.id, t.d, 8), 0);   /* the next cycle's TAU */
    assert_int_equal(l.rx_bad_frame, 0);
}

/* the CRC's byte table is the bitwise definition, entry by entry, and can_crc8 with it equals
 * the bitwise CRC over identifier and data on frames of every identifier */
static uint8_t crc8_bitwise_step(uint8_t crc, uint8_t byte)
{
    int b;
    crc ^= byte;
    for (b = 0; b < 8; ++b) {
        crc = (uint8_t)((crc & 0x80u) ? (((unsigned)crc << 1) ^ 0x1Du) : ((unsigned)crc << 1));
    }
    return crc;
}

static void test_crc_table_is_the_bitwise_crc(void **state)
{
    const uint8_t *t = can_crc8_table();
    uint32_t id, x = 12345u;
    int i;
    (void)state;
    for (i = 0; i < 256; ++i) {
        assert_int_equal(t[i], crc8_bitwise_step(0u, (uint8_t)i));
    }
    for (id = 0; id < 0x800u; ++id) {
        uint8_t d[8], crc = 0xFFu;
        for (i = 0; i < 8; ++i) {
            x = x * 1103515245u + 12345u;
            d[i] = (uint8_t)(x >> 16);
        }
        crc = crc8_bitwise_step(crc, (uint8_t)(id & 0xFFu));
        crc = crc8_bitwise_step(crc, (uint8_t)(id >> 8));
        for (i = 0; i < 7; ++i) {
            crc = crc8_bitwise_step(crc, d[i]);
        }
        assert_int_equal(can_crc8(id, d), (uint8_t)(crc ^ 0xFFu));
    }
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_crc_table_is_the_bitwise_crc),
        cmocka_unit_test(test_a_set_completes),
        cmocka_unit_test(test_buses_out_of_step_recover),
        cmocka_unit_test(test_a_lost_frame_is_a_bad_frame),
        cmocka_unit_test(test_the_applied_age_gives_the_applied_cycle),
        cmocka_unit_test(test_tau_frames_give_the_applied_torque),
        cmocka_unit_test(test_a_retrying_hosts_copies_are_told_apart),
        cmocka_unit_test(test_a_tau_frame_after_its_set_began_is_a_repeat),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
