/**
 * @file clock.h
 * @brief The STM32F405 clock tree: 168 MHz from the HSE through the main PLL
 *        (RM0090 section 6), every wait bounded.
 *
 *   HSE (HSE_HZ, a whole number of MHz, 4..26) / PLLM -> 1 MHz
 *   x PLLN 336 -> VCO 336 MHz; / PLLP 2 -> SYSCLK 168 MHz; / PLLQ 7 -> 48 MHz (USB, SDIO)
 *   AHB /1: HCLK 168 MHz; APB1 /4: PCLK1 42 MHz (timers x2: 84 MHz); APB2 /2: PCLK2 84 MHz
 *   Flash: 5 wait states (2.7-3.6 V at 168 MHz), prefetch, instruction and data caches.
 *   PWR: regulator scale 1 (needed above 144 MHz), the F405's reset value.
 *
 * When the HSE does not start within its bound (no crystal, or QEMU's
 * netduinoplus2, whose RCC reads 0), or the PLL does not lock, or the switch
 * does not take, the part stays on the 16 MHz HSI with all prescalers at 1,
 * and clock_init says which step failed: the program runs, slower, and knows.
 */
#ifndef STM32_CLOCK_H
#define STM32_CLOCK_H
#include <stdint.h>

#include "hw.h"

typedef enum {
    CLOCK_OK = 0,              /**< SYSCLK is the PLL from the HSE */
    CLOCK_ERR_HSE_TIMEOUT = 1, /**< HSERDY never came: HSI */
    CLOCK_ERR_PLL_TIMEOUT = 2, /**< PLLRDY never came: HSI */
    CLOCK_ERR_SWITCH_TIMEOUT = 3, /**< SWS never showed the PLL: HSI */
    CLOCK_ERR_HSE_HZ = 4       /**< HSE_HZ is not a whole MHz in 4..26 */
} clock_status_t;

typedef struct {
    clock_status_t status;
    uint32_t sysclk_hz, hclk_hz, pclk1_hz, pclk2_hz;
    uint32_t tim_apb1_hz; /**< the APB1 timers' clock (x2 when APB1 is divided) */
    uint32_t polls;       /**< passes of the bounded waits, all steps */
} clock_info_t;

/** Poll bound of each wait: at 16 MHz and a few cycles a pass, well over the 100 ms an HSE may take. */
#define CLOCK_WAIT_POLLS 400000u

clock_status_t clock_init(stm32_rcc_t *rcc, stm32_flash_t *flash, uint32_t hse_hz, clock_info_t *out);
const char *clock_status_str(clock_status_t s);
#endif
