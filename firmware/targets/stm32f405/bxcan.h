/**
 * @file bxcan.h
 * @brief The STM32F405's two bxCAN controllers (RM0090 section 32), polled,
 *        classic CAN with 11-bit identifiers: bit timing, acceptance filters
 *        for the DBC's identifiers, three transmit mailboxes, receive FIFO 0.
 *
 * The filter banks live in CAN1 and are shared: banks 0..CAN2SB-1 filter
 * CAN1, CAN2SB..27 CAN2 (RM0090 32.7.4). Each bank in 16-bit list mode holds
 * four exact identifiers (STID << 5, RTR and IDE 0), so a bus with n
 * identifiers takes ceil(n / 4) banks, the last padded by repeating its last
 * identifier. Everything else on the bus is dropped in hardware.
 *
 * QEMU models no bxCAN: this driver is tested against a register-level fake
 * (tests/c/stm32/test_bxcan.c) and has not yet run on silicon.
 */
#ifndef STM32_BXCAN_H
#define STM32_BXCAN_H
#include <stdint.h>

#include "hw.h"

typedef enum {
    BXCAN_OK = 0,
    BXCAN_ERR_BITRATE = -1,       /**< no BRP/TS1/TS2 gives the bit rate from this clock */
    BXCAN_ERR_INIT_TIMEOUT = -2,  /**< INAK did not come after INRQ */
    BXCAN_ERR_LEAVE_TIMEOUT = -3, /**< INAK did not go (no 11 recessive bits: a bus fault, or no transceiver) */
    BXCAN_ERR_FILTERS = -4,       /**< more identifiers than the 28 banks hold */
    BXCAN_ERR_TX_FULL = -5,       /**< all three mailboxes pending */
    BXCAN_ERR_ARG = -6            /**< an identifier above 0x7FF, or a DLC above 8 */
} bxcan_status_t;

#define BXCAN_BANKS 28
#define BXCAN_WAIT_POLLS 200000u

/** BTR for the bit rate from pclk_hz (the APB1 clock): 8..25 time quanta a bit, the sample point
 *  nearest sample_permille (875 for CiA 301). BXCAN_OK, or BXCAN_ERR_BITRATE. */
int bxcan_bit_timing(uint32_t pclk_hz, uint32_t bitrate, uint32_t sample_permille, uint32_t *btr);
/** Leave sleep, enter initialisation, set BTR and MCR (automatic bus-off recovery, transmit in request
 *  order, automatic retransmission), leave initialisation. */
int bxcan_init(stm32_can_t *can, uint32_t btr);
/** The acceptance filters (through CAN1's registers) for bus a (CAN1) and bus b (CAN2), FIFO 0. */
int bxcan_set_filters(stm32_can_t *can1, const uint16_t *ids_a, int na, const uint16_t *ids_b, int nb);
/** Queue one data frame in a free mailbox. */
int bxcan_send(stm32_can_t *can, uint32_t id, const uint8_t *d, int dlc);
/** 1 and the oldest frame of FIFO 0 (released), 0 if the FIFO is empty. *overruns counts FIFO overruns. */
int bxcan_recv(stm32_can_t *can, uint32_t *id, uint8_t d[8], int *dlc, uint32_t *overruns);
#endif
