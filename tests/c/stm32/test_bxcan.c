/* The STM32F405 port's bxCAN driver (firmware/targets/stm32f405/bxcan.c)
 * against a register-level fake of the two controllers (RM0090 section 32).
 * QEMU models no bxCAN, so this is where the driver is checked.
 *
 * The fake plays the hardware's side from its registers, in RAM with the
 * layout generated from the part's SVD:
 *   - in every bounded wait (hw_poll): INRQ -> INAK, SLEEP -> SLAK, as far as
 *     the fake's "alive" mode lets them (dead: nothing answers; stuck: INAK
 *     never clears, as on a bus held dominant);
 *   - between driver calls (fake_sync): a mailbox with TXRQ is sent (TME set,
 *     CODE the next empty one), a write to RF0R releases the FIFO's output
 *     (RFOM) or clears FOVR / FULL, and FMP follows the fake's queue;
 *   - fake_deliver: a frame on the bus of CAN1 or CAN2 passes the acceptance
 *     filters as the hardware evaluates them (banks split at CAN2SB; list or
 *     mask mode; 16- or 32-bit scale; FIFO assignment; FINIT stops reception),
 *     into a 3-deep FIFO (RFLM 0: an overrun overwrites the newest).
 * The identifiers come from the DBC (build/can/dbc_rx_ids.h). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "bxcan.h"
#include "dbc_rx_ids.h"

typedef struct {
    uint32_t id, ide, rtr, dlc;
    uint8_t d[8];
    uint32_t fmi;
} frame_t;

typedef struct {
    stm32_can_t r;          /* the registers the driver sees */
    frame_t fifo[2][3];
    int n[2];
    uint32_t placed_rf[2];  /* RF0R / RF1R as the fake last left them: another value is a write */
    uint32_t btr_at_leave;  /* BTR when INAK went from 1 to 0 */
    int leaves;
    frame_t sent[16];
    int n_sent;
} fake_can_t;

enum { ALIVE, DEAD, STUCK };
static fake_can_t F[2];
static int mode = ALIVE;
static uint32_t polls;

static void fake_reset(fake_can_t *f, int is_can1)
{
    memset(f, 0, sizeof *f);
    f->r.MCR = 0x00010002u; /* RM0090 32.9.2 reset values: SLEEP, DBF */
    f->r.MSR = 0x00000C02u; /* SLAK */
    f->r.TSR = 0x1C000000u; /* TME0..2 */
    f->r.BTR = 0x01230000u;
    if (is_can1) {
        f->r.FMR = 0x2A1C0E01u; /* FINIT, CAN2SB 14 */
    }
}

void hw_poll(void)
{
    int k;
    ++polls;
    if (mode == DEAD) {
        return;
    }
    for (k = 0; k < 2; ++k) {
        stm32_can_t *r = &F[k].r;
        const uint32_t inrq = r->MCR & CAN_MCR_INRQ_Msk, sleep = r->MCR & CAN_MCR_SLEEP_Msk;
        uint32_t msr = r->MSR;
        if (inrq) {
            msr |= CAN_MSR_INAK_Msk;
        } else if (mode != STUCK && (msr & CAN_MSR_INAK_Msk)) {
            msr &= ~CAN_MSR_INAK_Msk;
            F[k].btr_at_leave = r->BTR;
            F[k].leaves++;
        }
        msr = (sleep && !inrq) ? (msr | CAN_MSR_SLAK_Msk) : (msr & ~CAN_MSR_SLAK_Msk);
        r->MSR = msr;
    }
}

static void fifo_registers(fake_can_t *f, int q)
{
    volatile uint32_t *rf = q == 0 ? &f->r.RF0R : &f->r.RF1R;
    volatile uint32_t *mb = q == 0 ? &f->r.RI0R : &f->r.RI1R;
    uint32_t keep = *rf & (CAN_RF0R_FOVR0_Msk | CAN_RF0R_FULL0_Msk);
    if (f->n[q] > 0) {
        const frame_t *h = &f->fifo[q][0];
        mb[0] = (h->id << CAN_RI0R_STID_Pos) | (h->ide << 2) | (h->rtr << 1);
        mb[1] = h->dlc | (h->fmi << CAN_RDT0R_FMI_Pos);
        mb[2] = (uint32_t)h->d[0] | ((uint32_t)h->d[1] << 8) | ((uint32_t)h->d[2] << 16) | ((uint32_t)h->d[3] << 24);
        mb[3] = (uint32_t)h->d[4] | ((uint32_t)h->d[5] << 8) | ((uint32_t)h->d[6] << 16) | ((uint32_t)h->d[7] << 24);
    }
    *rf = keep | (uint32_t)f->n[q];
    f->placed_rf[q] = *rf;
}

static void fake_sync(void)
{
    int k, q, m;
    for (k = 0; k < 2; ++k) {
        fake_can_t *f = &F[k];
        uint32_t tsr, code = 3u;
        for (q = 0; q < 2; ++q) {
            volatile uint32_t *rf = q == 0 ? &f->r.RF0R : &f->r.RF1R;
            const uint32_t w = *rf;
            if (w != f->placed_rf[q]) { /* the driver wrote it */
                uint32_t st = f->placed_rf[q];
                if ((w & CAN_RF0R_RFOM0_Msk) && f->n[q] > 0) {
                    memmove(&f->fifo[q][0], &f->fifo[q][1], sizeof(frame_t) * 2u);
                    f->n[q]--;
                    st &= ~CAN_RF0R_FULL0_Msk;
                }
                if (w & CAN_RF0R_FOVR0_Msk) st &= ~CAN_RF0R_FOVR0_Msk; /* rc_w1 */
                if (w & CAN_RF0R_FULL0_Msk) st &= ~CAN_RF0R_FULL0_Msk;
                *rf = st;
            }
            fifo_registers(f, q);
        }
        tsr = f->r.TSR & ~(CAN_TSR_TME0_Msk | CAN_TSR_TME1_Msk | CAN_TSR_TME2_Msk | CAN_TSR_CODE_Msk);
        for (m = 0; m < 3; ++m) {
            volatile uint32_t *mb = &f->r.TI0R + 4 * m;
            if (mb[0] & CAN_TI0R_TXRQ_Msk) { /* on the bus */
                frame_t *s = &f->sent[f->n_sent++ % 16];
                int i;
                s->id = mb[0] >> CAN_TI0R_STID_Pos;
                s->ide = (mb[0] >> 2) & 1u;
                s->rtr = (mb[0] >> 1) & 1u;
                s->dlc = mb[1] & 0xFu;
                for (i = 0; i < 4; ++i) {
                    s->d[i] = (uint8_t)(mb[2] >> (8 * i));
                    s->d[4 + i] = (uint8_t)(mb[3] >> (8 * i));
                }
                mb[0] &= ~CAN_TI0R_TXRQ_Msk;
            }
        }
        /* all empty again after sending; CODE the next empty one */
        for (m = 2; m >= 0; --m) {
            tsr |= (CAN_TSR_TME0_Msk << m);
            code = (uint32_t)m;
        }
        f->r.TSR = tsr | (code << CAN_TSR_CODE_Pos);
    }
}

/* sync without transmitting: the mailboxes a test filled stay pending */
static void fake_hold_tx(fake_can_t *f)
{
    uint32_t tsr = f->r.TSR & ~(CAN_TSR_TME0_Msk | CAN_TSR_TME1_Msk | CAN_TSR_TME2_Msk | CAN_TSR_CODE_Msk);
    int m, code = -1;
    for (m = 2; m >= 0; --m) {
        volatile uint32_t *mb = &f->r.TI0R + 4 * m;
        if ((mb[0] & CAN_TI0R_TXRQ_Msk) == 0u) {
            tsr |= CAN_TSR_TME0_Msk << m;
            code = m;
        }
    }
    f->r.TSR = tsr | ((uint32_t)(code < 0 ? 0 : code) << CAN_TSR_CODE_Pos);
}

/* the hardware's acceptance filtering (RM0090 32.7.4), from CAN1's filter registers */
static int filters_accept(int k, const frame_t *fr, int *fifo, uint32_t *fmi)
{
    const stm32_can_t *r = &F[0].r;
    const uint32_t sb = (r->FMR & CAN_FMR_CAN2SB_Msk) >> CAN_FMR_CAN2SB_Pos;
    const volatile uint32_t *bank = &r->F0R1;
    const uint32_t w16 = (fr->id << 5) | (fr->rtr << 4) | (fr->ide << 3);
    const uint32_t w32 = (fr->id << 21) | (fr->ide << 2) | (fr->rtr << 1);
    uint32_t b, number[2] = {0, 0};
    if (r->FMR & CAN_FMR_FINIT_Msk) {
        return 0; /* reception off while the filters are initialised */
    }
    for (b = 0; b < BXCAN_BANKS; ++b) {
        const int mine = k == 0 ? b < sb : b >= sb;
        const int q = (int)((r->FFA1R >> b) & 1u), list = (int)((r->FM1R >> b) & 1u), s32 = (int)((r->FS1R >> b) & 1u);
        const uint32_t r1 = bank[2 * b], r2 = bank[2 * b + 1];
        const int nfilt = s32 ? (list ? 2 : 1) : (list ? 4 : 2);
        int hit = -1;
        if (!((r->FA1R >> b) & 1u)) {
            continue; /* inactive banks still count no filter numbers */
        }
        if (mine) {
            if (s32) {
                if (list) hit = (w32 == (r1 & ~1u)) ? 0 : (w32 == (r2 & ~1u)) ? 1 : -1;
                else hit = ((w32 ^ r1) & r2 & ~1u) == 0u ? 0 : -1;
            } else {
                const uint32_t h[4] = {r1 & 0xFFFFu, r1 >> 16, r2 & 0xFFFFu, r2 >> 16};
                if (list) {
                    int i;
                    for (i = 0; i < 4 && hit < 0; ++i) hit = (w16 == h[i]) ? i : -1;
                } else {
                    hit = ((w16 ^ h[0]) & h[1]) == 0u ? 0 : ((w16 ^ h[2]) & h[3]) == 0u ? 1 : -1;
                }
            }
            if (hit >= 0) {
                *fifo = q;
                *fmi = number[q] + (uint32_t)hit;
                return 1;
            }
            number[q] += (uint32_t)nfilt;
        }
    }
    return 0;
}

static int fake_deliver(int k, uint32_t id, uint32_t ide, uint32_t rtr, const uint8_t d[8])
{
    fake_can_t *f = &F[k];
    frame_t fr;
    int q;
    memset(&fr, 0, sizeof fr);
    fr.id = id;
    fr.ide = ide;
    fr.rtr = rtr;
    fr.dlc = 8;
    memcpy(fr.d, d, 8);
    if ((f->r.MSR & (CAN_MSR_INAK_Msk | CAN_MSR_SLAK_Msk)) != 0u || !filters_accept(k, &fr, &q, &fr.fmi)) {
        return 0;
    }
    if (f->n[q] == 3) {
        f->fifo[q][2] = fr; /* RFLM 0: the newest overwrites the last */
        (q == 0 ? &f->r.RF0R : &f->r.RF1R)[0] |= CAN_RF0R_FOVR0_Msk;
    } else {
        f->fifo[q][f->n[q]++] = fr;
        if (f->n[q] == 3) (q == 0 ? &f->r.RF0R : &f->r.RF1R)[0] |= CAN_RF0R_FULL0_Msk;
    }
    fifo_registers(f, q);
    return 1;
}

static int setup(void **state)
{
    (void)state;
    fake_reset(&F[0], 1);
    fake_reset(&F[1], 0);
    fifo_registers(&F[0], 0);
    fifo_registers(&F[0], 1);
    fifo_registers(&F[1], 0);
    fifo_registers(&F[1], 1);
    mode = ALIVE;
    polls = 0;
    return 0;
}

static void bit_timing_fields(uint32_t btr, uint32_t *brp, uint32_t *ts1, uint32_t *ts2)
{
    *brp = ((btr & CAN_BTR_BRP_Msk) >> CAN_BTR_BRP_Pos) + 1u;
    *ts1 = ((btr & CAN_BTR_TS1_Msk) >> CAN_BTR_TS1_Pos) + 1u;
    *ts2 = ((btr & CAN_BTR_TS2_Msk) >> CAN_BTR_TS2_Pos) + 1u;
}

static void test_bit_timing(void **state)
{
    static const uint32_t cases[][2] = {{42000000u, 1000000u}, {42000000u, 500000u}, {16000000u, 1000000u},
                                        {42000000u, 250000u}, {16000000u, 125000u}};
    uint32_t btr = 0, brp, ts1, ts2, i;
    (void)state;
    /* the port's case: PCLK1 42 MHz, 1 Mbit/s: BRP 3, 14 quanta, sample point 12/14 */
    assert_int_equal(bxcan_bit_timing(42000000u, 1000000u, 875u, &btr), BXCAN_OK);
    bit_timing_fields(btr, &brp, &ts1, &ts2);
    assert_int_equal(brp, 3);
    assert_int_equal(ts1, 11);
    assert_int_equal(ts2, 2);
    assert_int_equal((btr & CAN_BTR_SJW_Msk), 0); /* SJW 1 quantum */
    for (i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        uint32_t nq, sp;
        assert_int_equal(bxcan_bit_timing(cases[i][0], cases[i][1], 875u, &btr), BXCAN_OK);
        bit_timing_fields(btr, &brp, &ts1, &ts2);
        nq = 1u + ts1 + ts2;
        assert_int_equal(cases[i][0], brp * nq * cases[i][1]); /* the bit rate exactly */
        assert_in_range(nq, 8, 25);
        sp = 1000u * (1u + ts1) / nq;
        assert_in_range(sp, 850, 900); /* near CiA 301's 87.5 % */
    }
    assert_int_equal(bxcan_bit_timing(42000000u, 1100000u, 875u, &btr), BXCAN_ERR_BITRATE);
    assert_int_equal(bxcan_bit_timing(7000000u, 1000000u, 875u, &btr), BXCAN_ERR_BITRATE); /* 7 quanta at most */
    assert_int_equal(bxcan_bit_timing(42000000u, 0u, 875u, &btr), BXCAN_ERR_BITRATE);
}

static void test_init(void **state)
{
    uint32_t btr = 0;
    (void)state;
    assert_int_equal(bxcan_bit_timing(42000000u, 1000000u, 875u, &btr), BXCAN_OK);
    assert_int_equal(bxcan_init(&F[0].r, btr), BXCAN_OK);
    assert_int_equal(F[0].r.BTR, btr);
    assert_int_equal(F[0].btr_at_leave, btr); /* set while in initialisation */
    assert_int_equal(F[0].leaves, 1);
    assert_int_equal(F[0].r.MCR & (CAN_MCR_INRQ_Msk | CAN_MCR_SLEEP_Msk), 0);
    assert_true(F[0].r.MCR & CAN_MCR_ABOM_Msk);
    assert_true(F[0].r.MCR & CAN_MCR_TXFP_Msk);
    assert_false(F[0].r.MCR & (CAN_MCR_NART_Msk | CAN_MCR_TTCM_Msk | CAN_MCR_RFLM_Msk));
    assert_int_equal(F[0].r.MSR & (CAN_MSR_INAK_Msk | CAN_MSR_SLAK_Msk), 0);
}

static void test_init_timeouts(void **state)
{
    (void)state;
    mode = DEAD; /* no clock to the peripheral: nothing answers */
    assert_int_equal(bxcan_init(&F[1].r, 0u), BXCAN_ERR_INIT_TIMEOUT);
    assert_int_equal(polls, BXCAN_WAIT_POLLS); /* bounded */
    setup(NULL);
    mode = STUCK; /* 11 recessive bits never seen */
    assert_int_equal(bxcan_init(&F[1].r, 0u), BXCAN_ERR_LEAVE_TIMEOUT);
    assert_true(polls <= 2u * BXCAN_WAIT_POLLS);
}

static int in_list(uint32_t id, const uint16_t *l, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (l[i] == id) return 1;
    }
    return 0;
}

static void test_filters_dbc(void **state)
{
    static const uint16_t a[] = DBC_RX_IDS_A, b[] = DBC_RX_IDS_B;
    uint32_t id;
    int k;
    (void)state;
    assert_int_equal(bxcan_init(&F[0].r, 0u), BXCAN_OK);
    assert_int_equal(bxcan_init(&F[1].r, 0u), BXCAN_OK);
    assert_int_equal(bxcan_set_filters(&F[0].r, a, DBC_RX_N_A, b, DBC_RX_N_B), BXCAN_OK);
    assert_int_equal(F[0].r.FMR & CAN_FMR_FINIT_Msk, 0);
    fake_sync();
    for (k = 0; k < 2; ++k) {
        const uint16_t *l = k == 0 ? a : b;
        const int n = k == 0 ? DBC_RX_N_A : DBC_RX_N_B;
        int accepted = 0;
        for (id = 0; id <= 0x7FFu; ++id) {
            uint8_t d[8] = {(uint8_t)id, (uint8_t)(id >> 8), 1, 2, 3, 4, 5, (uint8_t)k}, got[8];
            uint32_t rid = 0, ov = 0;
            int dlc = 0;
            const int want = in_list(id, l, n);
            assert_int_equal(fake_deliver(k, id, 0, 0, d), want);
            assert_int_equal(fake_deliver(k, id, 0, 1, d), 0);  /* a remote frame of the same identifier */
            assert_int_equal(fake_deliver(k, id << 0, 1, 0, d), 0); /* an extended one with these STID bits */
            fake_sync();
            if (want) {
                ++accepted;
                assert_int_equal(F[k].n[0], 1); /* FIFO 0, the driver's */
                assert_int_equal(bxcan_recv(&F[k].r, &rid, got, &dlc, &ov), 1);
                fake_sync();
                assert_int_equal(rid, id);
                assert_int_equal(dlc, 8);
                assert_memory_equal(got, d, 8);
                assert_int_equal(ov, 0);
            }
            assert_int_equal(bxcan_recv(&F[k].r, &rid, got, &dlc, &ov), 0);
            assert_int_equal(F[k].n[1], 0); /* nothing in FIFO 1 */
        }
        assert_int_equal(accepted, n);
    }
}

static void test_filters_limits(void **state)
{
    uint16_t many[113];
    int i;
    (void)state;
    for (i = 0; i < 113; ++i) {
        many[i] = (uint16_t)(0x100 + i);
    }
    /* 28 banks of 4 hold 112 identifiers */
    assert_int_equal(bxcan_set_filters(&F[0].r, many, 108, many, 4), BXCAN_OK);
    assert_int_equal(bxcan_set_filters(&F[0].r, many, 109, many, 4), BXCAN_ERR_FILTERS);
    assert_int_equal(bxcan_set_filters(&F[0].r, many, 0, many, 4), BXCAN_ERR_FILTERS);
    many[3] = 0x800u;
    assert_int_equal(bxcan_set_filters(&F[0].r, many, 4, many + 8, 4), BXCAN_ERR_ARG);
}

static void test_send(void **state)
{
    const uint8_t d[8] = {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88};
    int i;
    (void)state;
    fake_sync();
    assert_int_equal(bxcan_send(&F[0].r, 0x110u, d, 8), BXCAN_OK);
    assert_int_equal(F[0].r.TI0R, (0x110u << 21) | 1u);
    assert_int_equal(F[0].r.TDT0R, 8u);
    assert_int_equal(F[0].r.TDL0R, 0x44332211u);
    assert_int_equal(F[0].r.TDH0R, 0x88776655u);
    fake_hold_tx(&F[0]);
    assert_int_equal(bxcan_send(&F[0].r, 0x1F0u, d, 8), BXCAN_OK);
    fake_hold_tx(&F[0]);
    assert_int_equal(bxcan_send(&F[0].r, 0x7E2u, d, 3), BXCAN_OK);
    fake_hold_tx(&F[0]);
    assert_int_equal(bxcan_send(&F[0].r, 0x111u, d, 8), BXCAN_ERR_TX_FULL); /* three mailboxes */
    assert_int_equal(bxcan_send(&F[0].r, 0x800u, d, 8), BXCAN_ERR_ARG);
    assert_int_equal(bxcan_send(&F[0].r, 0x100u, d, 9), BXCAN_ERR_ARG);
    fake_sync(); /* on the bus, in mailbox order */
    assert_int_equal(F[0].n_sent, 3);
    assert_int_equal(F[0].sent[0].id, 0x110u);
    assert_int_equal(F[0].sent[1].id, 0x1F0u);
    assert_int_equal(F[0].sent[2].id, 0x7E2u);
    assert_int_equal(F[0].sent[2].dlc, 3u);
    assert_memory_equal(F[0].sent[2].d, "\x11\x22\x33\0\0\0\0\0", 8); /* unused bytes zero */
    for (i = 0; i < 3; ++i) {
        assert_int_equal(F[0].sent[i].ide | F[0].sent[i].rtr, 0);
    }
    assert_int_equal(bxcan_send(&F[0].r, 0x111u, d, 8), BXCAN_OK); /* free again */
}

static void test_overrun(void **state)
{
    static const uint16_t a[] = DBC_RX_IDS_A, b[] = DBC_RX_IDS_B;
    uint8_t d[8] = {0}, got[8];
    uint32_t rid, ov = 0;
    int dlc, i, n = 0;
    (void)state;
    assert_int_equal(bxcan_init(&F[1].r, 0u), BXCAN_OK);
    assert_int_equal(bxcan_set_filters(&F[0].r, a, DBC_RX_N_A, b, DBC_RX_N_B), BXCAN_OK);
    fake_sync();
    for (i = 0; i < 4; ++i) { /* four frames of bus b into a FIFO of three */
        d[0] = (uint8_t)i;
        assert_int_equal(fake_deliver(1, b[i], 0, 0, d), 1);
    }
    fake_sync();
    while (bxcan_recv(&F[1].r, &rid, got, &dlc, &ov) == 1) {
        fake_sync();
        assert_int_equal(rid, b[n < 2 ? n : 3]); /* the third was overwritten by the fourth */
        ++n;
    }
    assert_int_equal(n, 3);
    assert_int_equal(ov, 1);
    fake_sync();
    assert_int_equal(F[1].r.RF0R & CAN_RF0R_FOVR0_Msk, 0); /* cleared by the driver */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_bit_timing, setup),     cmocka_unit_test_setup(test_init, setup),
        cmocka_unit_test_setup(test_init_timeouts, setup),  cmocka_unit_test_setup(test_filters_dbc, setup),
        cmocka_unit_test_setup(test_filters_limits, setup), cmocka_unit_test_setup(test_send, setup),
        cmocka_unit_test_setup(test_overrun, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
