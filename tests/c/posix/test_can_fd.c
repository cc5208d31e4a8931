/* The controller's CAN FD frame handling (can_fd.c): a cycle's two 64-byte state frames make a set
 * with 7 joints and a 6-D wrench per arm; a bad CRC, a wrong length, a frame of another cycle and the SNA value
 * are told apart; the command frames carry the torques on the DBC's grid with their CRC; the slcan FD lines
 * format and parse both ways. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "can_crc.h"
#include "can_fd.h"
#include "dualarm_vdc_fd.h"

/* arm b's state frame of cycle k: q_j = 0.1 j (+ b), qd_j = -0.01 j, wrench rows 1 + i, contact 5 N */
static void state_frame(int b, uint32_t k, uint8_t d[64], uint32_t *id)
{
    struct dualarm_vdc_fd_state_fd_a_t m;
    memset(&m, 0, sizeof m);
    m.cycle = k;
    m.contact_force = dualarm_vdc_fd_state_fd_a_contact_force_encode(b == 0 ? 5.0f : 0.0f);
    m.q1 = dualarm_vdc_fd_state_fd_a_q1_encode(0.1f + (float)b);
    m.q7 = dualarm_vdc_fd_state_fd_a_q7_encode(0.7f + (float)b);
    m.qd1 = dualarm_vdc_fd_state_fd_a_qd1_encode(-0.01f);
    m.qd7 = dualarm_vdc_fd_state_fd_a_qd7_encode(-0.07f);
    m.fx = dualarm_vdc_fd_state_fd_a_fx_encode(1.0f);
    m.mz = dualarm_vdc_fd_state_fd_a_mz_encode(6.0f);
    m.alive = (uint8_t)(k & 0xF);
    *id = b == 0 ? 0x140u : 0x240u;
    dualarm_vdc_fd_state_fd_a_pack(d, &m, 64);
    d[63] = can_crc8_len(*id, d, 64);
}

static int feed(can_fd_rx_t *r, app_link_t *l, uint32_t k, app_state_t *s)
{
    uint8_t d[64];
    uint32_t id;
    int b, n = 0;
    for (b = 0; b < 2; ++b) {
        state_frame(b, k, d, &id);
        n += can_fd_rx_frame(r, l, id, d, 64, s);
    }
    return n;
}

static void test_a_set_carries_seven_joints_and_six_rows(void **st)
{
    can_fd_rx_t r;
    app_link_t l;
    app_state_t s;
    (void)st;
    can_fd_rx_reset(&r);
    memset(&l, 0, sizeof l);
    assert_int_equal(feed(&r, &l, 41, &s), 1);
    assert_int_equal(s.cycle, 41);
    assert_int_equal(s.n_dof, 7);
    assert_true(fabsf((float)s.m.q[0][0] - 0.1f) < 1e-4f && fabsf((float)s.m.q[1][6] - 1.7f) < 1e-4f);
    assert_true(fabsf((float)s.m.qd[0][6] + 0.07f) < 3e-4f);
    assert_true(fabsf((float)s.m.wrench[1][0] - 1.0f) < 0.02f && fabsf((float)s.m.wrench[0][5] - 6.0f) < 0.005f);
    assert_true(fabsf((float)s.m.f_contact - 5.0f) < 0.02f);
    assert_int_equal(l.rx_bad_frame, 0);
    assert_int_equal(can_fd_rx_repeat(&r, 0x140u, (uint8_t[64]){[62] = 41 & 0xF}, 64), 1);
}

static void test_damage_is_rejected_and_counted(void **st)
{
    can_fd_rx_t r;
    app_link_t l;
    app_state_t s;
    uint8_t d[64], e[64];
    uint32_t id, id2;
    int byte, bit;
    (void)st;
    can_fd_rx_reset(&r);
    memset(&l, 0, sizeof l);
    state_frame(0, 7, d, &id);
    for (byte = 0; byte < 64; ++byte) { /* every single-bit error of the frame fails its CRC */
        for (bit = 0; bit < 8; ++bit) {
            memcpy(e, d, 64);
            e[byte] ^= (uint8_t)(1u << bit);
            assert_int_equal(can_fd_rx_frame(&r, &l, id, e, 64, &s), 0);
        }
    }
    assert_int_equal(l.rx_bad_frame, 64 * 8);
    assert_int_equal(can_fd_rx_frame(&r, &l, id, d, 48, &s), 0); /* a wrong length */
    assert_int_equal(l.rx_bad_frame, 64 * 8 + 1);
    /* arm a's frame of cycle 7, then arm b's of cycle 8 (another alive counter): the set of 7 goes */
    assert_int_equal(can_fd_rx_frame(&r, &l, id, d, 64, &s), 0);
    state_frame(1, 8, e, &id2);
    assert_int_equal(can_fd_rx_frame(&r, &l, id2, e, 64, &s), 0);
    assert_int_equal(l.rx_bad_frame, 64 * 8 + 2);
    state_frame(0, 8, d, &id);
    assert_int_equal(can_fd_rx_frame(&r, &l, id, d, 64, &s), 1); /* cycle 8 completes */
    assert_int_equal(s.cycle, 8);
    /* the same alive counter but another cycle (8 and 24): broken */
    state_frame(0, 24, d, &id);
    state_frame(1, 8, e, &id2);
    assert_int_equal(can_fd_rx_frame(&r, &l, id, d, 64, &s), 0);
    assert_int_equal(can_fd_rx_frame(&r, &l, id2, e, 64, &s), 0);
    assert_int_equal(l.rx_bad_frame, 64 * 8 + 3);
    /* another identifier is not the controller's: ignored, not counted */
    assert_int_equal(can_fd_rx_frame(&r, &l, 0x150u, d, 16, &s), 0);
    assert_int_equal(l.rx_bad_frame, 64 * 8 + 3);
}

static void test_sna_reads_as_nan(void **st)
{
    can_fd_rx_t r;
    app_link_t l;
    app_state_t s;
    uint8_t d[64];
    uint32_t id;
    struct dualarm_vdc_fd_state_fd_a_t m;
    (void)st;
    can_fd_rx_reset(&r);
    memset(&l, 0, sizeof l);
    state_frame(0, 3, d, &id);
    dualarm_vdc_fd_state_fd_a_unpack(&m, d, 64);
    m.q4 = -65536; /* the 17-bit signal's SNA */
    m.my = INT16_MIN;
    dualarm_vdc_fd_state_fd_a_pack(d, &m, 64);
    d[63] = can_crc8_len(id, d, 64);
    assert_int_equal(can_fd_rx_frame(&r, &l, id, d, 64, &s), 0);
    state_frame(1, 3, d, &id);
    assert_int_equal(can_fd_rx_frame(&r, &l, id, d, 64, &s), 1);
    assert_true(isnan((float)s.m.q[0][3]) && isnan((float)s.m.wrench[0][4]));
    assert_false(isnan((float)s.m.q[0][2]));
}

static void test_commands_round_trip_on_the_grid(void **st)
{
    app_cmd_t c;
    uint32_t id[3];
    int len[3], j, n;
    uint8_t d[3][CAN_FD_MAX_LEN];
    struct dualarm_vdc_fd_cmd_fd_a_t m;
    struct dualarm_vdc_fd_status_fd_t sm;
    (void)st;
    memset(&c, 0, sizeof c);
    c.cycle = 20;
    for (j = 0; j < 7; ++j) {
        c.tau[0][j] = (vdc_real)(1.234f * (float)(j + 1));
        c.tau[1][j] = (vdc_real)(-0.005f * (float)(j + 1));
    }
    c.tau[1][6] = (vdc_real)NAN;      /* sent as 0 */
    c.tau[0][6] = (vdc_real)1000.0f;  /* saturated at 327.67 */
    n = can_fd_tx_command(&c, id, len, d);
    assert_int_equal(n, 3); /* every 10th cycle: STATUS_FD too */
    assert_int_equal(id[0], 0x150u);
    assert_int_equal(id[1], 0x250u);
    assert_int_equal(id[2], 0x1F0u);
    assert_int_equal(len[0], 16);
    assert_int_equal(len[2], 8);
    assert_int_equal(d[0][15], can_crc8_len(id[0], d[0], 16));
    assert_int_equal(d[2][7], can_crc8_len(id[2], d[2], 8));
    dualarm_vdc_fd_cmd_fd_a_unpack(&m, d[0], 16);
    assert_int_equal(m.tau1, 123);  /* 1.234 N m to the nearest 0.01 */
    assert_int_equal(m.tau2, 247);
    assert_int_equal(m.tau7, 32767);
    assert_int_equal(m.alive, 20 & 0xF);
    dualarm_vdc_fd_cmd_fd_a_unpack(&m, d[1], 16);
    assert_int_equal(m.tau1, -1);   /* -0.005 rounds away from zero */
    assert_int_equal(m.tau7, 0);
    dualarm_vdc_fd_status_fd_unpack(&sm, d[2], 8);
    assert_int_equal(sm.cycle, 20);
    c.cycle = 21;
    assert_int_equal(can_fd_tx_command(&c, id, len, d), 2);
}

static void test_slcan_fd_lines_both_ways(void **st)
{
    uint8_t d[64], e[64];
    char buf[160];
    uint32_t id = 0;
    int len = 0, n, i;
    (void)st;
    for (i = 0; i < 64; ++i) d[i] = (uint8_t)(i * 7);
    n = slcan_format_fd_frame(buf, 0x240u, d, 64);
    assert_int_equal(n, 5 + 128 + 1);
    assert_int_equal(buf[0], 'b');
    assert_int_equal(buf[4], 'F');
    assert_int_equal(slcan_parse_fd_line(buf, n - 1, &id, &len, e), 1);
    assert_int_equal(id, 0x240u);
    assert_int_equal(len, 64);
    assert_memory_equal(d, e, 64);
    assert_int_equal(slcan_format_fd_frame(buf, 0x150u, d, 13), -1); /* not an FD length */
    assert_int_equal(slcan_parse_fd_line("d15010A", 7, &id, &len, e), 1);
    assert_int_equal(len, 1);
    assert_int_equal(e[0], 0x0A);
    assert_int_equal(slcan_parse_fd_line("t1401", 5, &id, &len, e), -1); /* too short for its DLC */
    assert_int_equal(slcan_parse_fd_line("b140G", 5, &id, &len, e), -1);
    assert_int_equal(slcan_parse_fd_line("Y5", 2, &id, &len, e), 0);   /* a command (the data bit rate) */
    assert_int_equal(can_fd_dlc_len(9), 12);
    assert_int_equal(can_fd_len_dlc(48), 14);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_set_carries_seven_joints_and_six_rows),
        cmocka_unit_test(test_damage_is_rejected_and_counted),
        cmocka_unit_test(test_sna_reads_as_nan),
        cmocka_unit_test(test_commands_round_trip_on_the_grid),
        cmocka_unit_test(test_slcan_fd_lines_both_ways),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
