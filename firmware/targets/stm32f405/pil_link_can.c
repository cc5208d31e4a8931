/* The PIL links over the STM32F405's two bxCAN controllers (LINK=can: a board
 * on the plant host's CAN adapters, the DBC's bus a on CAN1, bus b on CAN2).
 * QEMU models no bxCAN: this build is compiled and its driver tested against
 * a register-level fake, not run. */
#include "board.h"
#include "bxcan.h"
#include "dbc_rx_ids.h"
#include "pil_link.h"
#include "platform.h"

static stm32_can_t *const C[2] = {CAN1, CAN2};
static uint32_t overruns[2], tx_full[2];

void link_init(void)
{
    static const uint16_t ids_a[] = DBC_RX_IDS_A, ids_b[] = DBC_RX_IDS_B;
    uint32_t btr = 0u;
    int r;
    RCC->AHB1ENR |= RCC_AHB1ENR_GPIOBEN_Msk;
    RCC->APB1ENR |= RCC_APB1ENR_CAN1EN_Msk | RCC_APB1ENR_CAN2EN_Msk; /* CAN2 needs CAN1's clock (its filters) */
    gpio_af(GPIOB, 8u, 9u);
    gpio_af(GPIOB, 9u, 9u);
    gpio_af(GPIOB, 12u, 9u);
    gpio_af(GPIOB, 13u, 9u);
    r = bxcan_bit_timing(board_clock()->pclk1_hz, CAN_BITRATE, 875u, &btr);
    if (r == BXCAN_OK) r = bxcan_init(CAN1, btr);
    if (r == BXCAN_OK) r = bxcan_init(CAN2, btr);
    if (r == BXCAN_OK) r = bxcan_set_filters(CAN1, ids_a, DBC_RX_N_A, ids_b, DBC_RX_N_B);
    if (r != BXCAN_OK) {
        plat_put_kv("CAN init failed", (uint32_t)-r);
        plat_exit(6);
    }
}

int link_recv_frame(int b, uint32_t *id, uint8_t d[8], int *dlc)
{
    return bxcan_recv(C[b], id, d, dlc, &overruns[b]);
}

int link_send_frame(int b, uint32_t id, const uint8_t d[8])
{
    const int r = bxcan_send(C[b], id, d, 8);
    if (r != BXCAN_OK) {
        ++tx_full[b];
    }
    return r;
}
