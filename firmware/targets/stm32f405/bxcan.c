#include "bxcan.h"

#include <stddef.h>

/* the mailboxes and the FIFOs are 4 registers each, 16 bytes apart; the filter banks 2 registers, 8 bytes */
typedef char check_tx_stride[(offsetof(stm32_can_t, TI1R) - offsetof(stm32_can_t, TI0R) == 16u) ? 1 : -1];
typedef char check_bank_stride[(offsetof(stm32_can_t, F1R1) - offsetof(stm32_can_t, F0R1) == 8u) ? 1 : -1];
typedef char check_banks[(offsetof(stm32_can_t, F27R2) - offsetof(stm32_can_t, F0R1) == 8u * 27u + 4u) ? 1 : -1];

static int wait_msr(stm32_can_t *can, uint32_t mask, uint32_t want)
{
    uint32_t n;
    for (n = 0; n < BXCAN_WAIT_POLLS; ++n) {
        if ((can->MSR & mask) == want) {
            return 1;
        }
        hw_poll();
    }
    return 0;
}

int bxcan_bit_timing(uint32_t pclk_hz, uint32_t bitrate, uint32_t sample_permille, uint32_t *btr)
{
    uint32_t brp, best = 0u, best_err = 0xFFFFFFFFu;
    if (bitrate == 0u) {
        return BXCAN_ERR_BITRATE;
    }
    for (brp = 1u; brp <= 1024u; ++brp) {
        uint32_t nq, ts1, ts2, err, sp;
        if (pclk_hz % (brp * bitrate) != 0u) {
            continue;
        }
        nq = pclk_hz / (brp * bitrate); /* time quanta a bit: 1 (sync) + TS1 + TS2 */
        if (nq < 8u || nq > 25u) {
            continue;
        }
        /* TS1 (1..16) so that (1 + TS1) / nq is nearest the sample point; TS2 (1..8) the rest */
        ts1 = (sample_permille * nq + 500u) / 1000u - 1u;
        if (ts1 > 16u) {
            ts1 = 16u;
        }
        ts2 = nq - 1u - ts1;
        if (ts2 < 1u || ts2 > 8u) {
            continue;
        }
        sp = 1000u * (1u + ts1) / nq;
        err = sp > sample_permille ? sp - sample_permille : sample_permille - sp;
        if (err < best_err) {       /* the first (smallest prescaler, most quanta) of equal errors wins */
            best_err = err;
            best = ((brp - 1u) << CAN_BTR_BRP_Pos) | ((ts1 - 1u) << CAN_BTR_TS1_Pos) | ((ts2 - 1u) << CAN_BTR_TS2_Pos) |
                   (0u << CAN_BTR_SJW_Pos); /* SJW 1 quantum */
        }
    }
    if (best_err == 0xFFFFFFFFu) {
        return BXCAN_ERR_BITRATE;
    }
    *btr = best;
    return BXCAN_OK;
}

int bxcan_init(stm32_can_t *can, uint32_t btr)
{
    can->MCR = (can->MCR & ~CAN_MCR_SLEEP_Msk) | CAN_MCR_INRQ_Msk; /* out of sleep, into initialisation */
    if (!wait_msr(can, CAN_MSR_INAK_Msk | CAN_MSR_SLAK_Msk, CAN_MSR_INAK_Msk)) {
        return BXCAN_ERR_INIT_TIMEOUT;
    }
    /* bus-off recovery without software, transmit in request order (the cycle's frames keep their order),
     * retransmission on; no time-triggered mode, FIFO overwritten on overrun (the newest state wins) */
    can->MCR = CAN_MCR_INRQ_Msk | CAN_MCR_ABOM_Msk | CAN_MCR_TXFP_Msk;
    can->BTR = btr;
    can->MCR &= ~CAN_MCR_INRQ_Msk;
    if (!wait_msr(can, CAN_MSR_INAK_Msk, 0u)) {
        return BXCAN_ERR_LEAVE_TIMEOUT;
    }
    return BXCAN_OK;
}

static uint32_t filter16(uint16_t id)
{
    return (uint32_t)id << 5; /* STID[10:0] in bits 15..5; RTR, IDE, EXID[17:15] zero: data frames, standard */
}

/* the banks of one bus from `first`: four identifiers each, in list mode; returns the next free bank */
static int set_banks(stm32_can_t *can1, int first, const uint16_t *ids, int n)
{
    volatile uint32_t *fr = &can1->F0R1;
    int k, bank = first;
    for (k = 0; k < n; k += 4, ++bank) {
        uint32_t f[4];
        int j;
        for (j = 0; j < 4; ++j) {
            f[j] = filter16(ids[k + j < n ? k + j : n - 1]);
        }
        fr[2 * bank] = f[0] | (f[1] << 16);
        fr[2 * bank + 1] = f[2] | (f[3] << 16);
        can1->FM1R |= 1u << bank;    /* list mode */
        can1->FS1R &= ~(1u << bank); /* dual 16-bit scale */
        can1->FFA1R &= ~(1u << bank); /* FIFO 0 */
        can1->FA1R |= 1u << bank;
    }
    return bank;
}

int bxcan_set_filters(stm32_can_t *can1, const uint16_t *ids_a, int na, const uint16_t *ids_b, int nb)
{
    int i, banks_a = (na + 3) / 4, banks_b = (nb + 3) / 4;
    if (na < 0 || nb < 0 || banks_a + banks_b > BXCAN_BANKS || banks_a < 1 || banks_a > 27) {
        return BXCAN_ERR_FILTERS;
    }
    for (i = 0; i < na; ++i) {
        if (ids_a[i] > 0x7FFu) return BXCAN_ERR_ARG;
    }
    for (i = 0; i < nb; ++i) {
        if (ids_b[i] > 0x7FFu) return BXCAN_ERR_ARG;
    }
    can1->FMR |= CAN_FMR_FINIT_Msk;
    can1->FA1R = 0u; /* all banks off while they change */
    /* CAN2's banks start after bus a's */
    can1->FMR = (can1->FMR & ~CAN_FMR_CAN2SB_Msk) | ((uint32_t)banks_a << CAN_FMR_CAN2SB_Pos);
    (void)set_banks(can1, 0, ids_a, na);
    (void)set_banks(can1, banks_a, ids_b, nb);
    can1->FMR &= ~CAN_FMR_FINIT_Msk;
    return BXCAN_OK;
}

int bxcan_send(stm32_can_t *can, uint32_t id, const uint8_t *d, int dlc)
{
    volatile uint32_t *mb;
    uint32_t tsr = can->TSR, m;
    if (id > 0x7FFu || dlc < 0 || dlc > 8) {
        return BXCAN_ERR_ARG;
    }
    if ((tsr & (CAN_TSR_TME0_Msk | CAN_TSR_TME1_Msk | CAN_TSR_TME2_Msk)) == 0u) {
        return BXCAN_ERR_TX_FULL;
    }
    m = (tsr & CAN_TSR_CODE_Msk) >> CAN_TSR_CODE_Pos; /* the next empty mailbox, as the hardware names it */
    if (m > 2u) {
        return BXCAN_ERR_TX_FULL;
    }
    mb = &can->TI0R + 4u * m; /* TIxR, TDTxR, TDLxR, TDHxR */
    mb[1] = (uint32_t)dlc;
    mb[2] = (uint32_t)(dlc > 0 ? d[0] : 0u) | ((uint32_t)(dlc > 1 ? d[1] : 0u) << 8) |
            ((uint32_t)(dlc > 2 ? d[2] : 0u) << 16) | ((uint32_t)(dlc > 3 ? d[3] : 0u) << 24);
    mb[3] = (uint32_t)(dlc > 4 ? d[4] : 0u) | ((uint32_t)(dlc > 5 ? d[5] : 0u) << 8) |
            ((uint32_t)(dlc > 6 ? d[6] : 0u) << 16) | ((uint32_t)(dlc > 7 ? d[7] : 0u) << 24);
    mb[0] = (id << CAN_TI0R_STID_Pos) | CAN_TI0R_TXRQ_Msk; /* standard data frame: IDE 0, RTR 0 */
    return BXCAN_OK;
}

int bxcan_recv(stm32_can_t *can, uint32_t *id, uint8_t d[8], int *dlc, uint32_t *overruns)
{
    const uint32_t rf = can->RF0R, fovr = rf & CAN_RF0R_FOVR0_Msk;
    uint32_t lo, hi, rir;
    int i;
    if (fovr != 0u) {
        ++*overruns;
    }
    if ((rf & CAN_RF0R_FMP0_Msk) == 0u) {
        if (fovr != 0u) {
            can->RF0R = CAN_RF0R_FOVR0_Msk; /* rc_w1 */
        }
        return 0;
    }
    rir = can->RI0R;
    *id = (rir >> CAN_RI0R_STID_Pos) & 0x7FFu;
    *dlc = (int)(can->RDT0R & CAN_RDT0R_DLC_Msk);
    if (*dlc > 8) {
        *dlc = 8;
    }
    lo = can->RDL0R;
    hi = can->RDH0R;
    for (i = 0; i < 4; ++i) {
        d[i] = (uint8_t)(lo >> (8 * i));
        d[4 + i] = (uint8_t)(hi >> (8 * i));
    }
    can->RF0R = CAN_RF0R_RFOM0_Msk | fovr; /* release (the next frame comes into the output mailbox); FOVR rc_w1 */
    if ((rir & (CAN_RI0R_IDE_Msk | CAN_RI0R_RTR_Msk)) != 0u) {
        return 0; /* the filters pass neither, but a remote or extended frame is never ours */
    }
    return 1;
}
